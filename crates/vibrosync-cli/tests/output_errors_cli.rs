//! An output file that cannot be written is named as the user gave it (the temporary file it is
//! written through is mentioned beside it, never instead of it).

mod common;

#[test]
fn an_unwritable_json_names_the_users_file() {
    // /proc takes no new files: the temporary file beside the target cannot be created.
    if !std::path::Path::new("/proc/self").exists() {
        return; // not Linux: nothing to test this way
    }
    let st = common::vibrosync()
        .args([
            "analyze",
            "paper-fig9",
            "--json",
            "/proc/vibrosync-test.json",
        ])
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("cannot write /proc/vibrosync-test.json (through the temporary file /proc/."),
        "{err}"
    );
}
