//! File output: atomic writes (temporary name, then rename) so nothing is half-written.

use anyhow::{Context, Result};
use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    with_temp_file(path, |tmp| {
        std::fs::write(tmp, bytes).with_context(|| {
            format!(
                "cannot write {} (through the temporary file {} beside it)",
                path.display(),
                tmp.display()
            )
        })
    })
}

/// Lets `draw` write a temporary file next to `path` (same extension, so that writers that
/// look at it pick the right format), then renames it into place; on error the temporary file
/// is removed and `path` is left as it was.
pub fn with_temp_file(path: &Path, draw: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    anyhow::ensure!(
        !path.is_dir(),
        "cannot write {}: it is a directory (give a file name)",
        path.display()
    );
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create directory {}", dir.display()))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_string())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}.{ext}", std::process::id()));
    let r = draw(&tmp);
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return r;
    }
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", path.display()));
    }
    Ok(())
}
