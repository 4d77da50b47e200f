//! Sharded sweeps: the K-th of N disjoint, deterministic shares of a sweep's points, each run
//! anywhere into its own directory (a batch scheduler's array task), and [`merge`], which joins
//! the shares' journals into the one table of the whole sweep.
//!
//! Point `i` belongs to share `K` of `N` when `i mod N = K - 1` (K counts from 1): the shares
//! are disjoint, cover every point, do not depend on where or when they run, and interleave
//! over the grid, so that a region of slow points is spread over all shares.

use super::point::PointRecord;
use super::store::{self, Header, JOURNAL, TABLE};
use super::{SweepError, Table};
use crate::error::FieldError;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Share `k` of `n` (1 <= k <= n).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which share, from 1.
    pub k: usize,
    /// How many shares.
    pub n: usize,
}

impl Shard {
    /// Reads `K/N` (1 <= K <= N); the error names the value and the rule.
    pub fn parse(text: &str) -> Result<Shard, FieldError> {
        let err = |rule: &str| FieldError {
            path: "--shard".into(),
            value: format!("\"{text}\""),
            rule: rule.into(),
        };
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| err("must be K/N, e.g. 2/8 (share K of N, 1 <= K <= N)"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| err("must be K/N with K a whole number from 1 to N"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| err("must be K/N with N a whole number >= 1"))?;
        if n == 0 || k == 0 || k > n {
            return Err(err("must be K/N with 1 <= K <= N"));
        }
        Ok(Shard { k, n })
    }

    /// Whether point `i` belongs to this share.
    pub fn contains(&self, i: usize) -> bool {
        i % self.n == self.k - 1
    }

    /// The share that point `i` belongs to, among `n` shares.
    pub fn of_point(i: usize, n: usize) -> Shard {
        Shard { k: i % n + 1, n }
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// A point the merged directories do not hold.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingPoint {
    /// Index of the point in the grid.
    pub index: usize,
    /// (axis path, value) of the point, when a share's header has the axis values.
    pub parameters: Vec<(String, f64)>,
    /// The share it belongs to, when the shares agree on N.
    pub shard: Option<Shard>,
}

impl fmt::Display for MissingPoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "point {}", self.index)?;
        if !self.parameters.is_empty() {
            let p: Vec<String> = self
                .parameters
                .iter()
                .map(|(a, v)| format!("{a} = {}", super::point::fmt_f64(*v)))
                .collect();
            write!(f, " ({})", p.join(", "))?;
        }
        if let Some(s) = self.shard {
            write!(f, " of share {s}")?;
        }
        Ok(())
    }
}

/// What [`merge`] did.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// The header of the whole sweep (as an unsharded run writes it).
    pub header: Header,
    /// Points found, over all directories.
    pub found: usize,
    /// The points no directory holds, by index.
    pub missing: Vec<MissingPoint>,
    /// The table, when no point is missing (then also written as `points.csv`).
    pub table: Option<Table>,
}

/// Joins the journals of `dirs` (shares of one sweep, or whole or partial runs of it) into
/// `out`: its header as an unsharded run writes it, the journal of every point found, sorted by
/// index, and, when no point is missing, the final table `points.csv`, byte for byte the table
/// of an unsharded run. A directory of another sweep (other fingerprint) is refused, naming it;
/// `out` may already hold points of the same sweep (they count). With points missing, nothing
/// but the header and the journal is written, and `vibrosync sweep SWEEP --out OUT` computes
/// exactly the missing points.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport, SweepError> {
    if dirs.is_empty() {
        return Err(SweepError::Invalid(vec![FieldError {
            path: "DIR".into(),
            value: "none".into(),
            rule: "name at least one sweep directory to merge".into(),
        }]));
    }
    let mut headers = Vec::new();
    for d in dirs {
        if !d.join(store::HEADER).exists() {
            return Err(SweepError::Io {
                path: d.display().to_string(),
                reason: format!("is not a sweep directory (no {})", store::HEADER),
            });
        }
        headers.push(Header::read(d)?);
    }
    let first = &headers[0];
    for (d, h) in dirs.iter().zip(&headers).skip(1) {
        if h.fingerprint != first.fingerprint {
            return Err(SweepError::OtherSweep {
                dir: d.display().to_string(),
                found: format!(
                    "'{}' ({} points, fingerprint {})",
                    h.name, h.points, h.fingerprint
                ),
                first: dirs[0].display().to_string(),
                expected: format!(
                    "'{}' ({} points, fingerprint {})",
                    first.name, first.points, first.fingerprint
                ),
            });
        }
    }
    let whole = Header {
        shard: None,
        axis_values: None,
        ..first.clone()
    };
    let axis_values = headers.iter().find_map(|h| h.axis_values.clone());
    let shares: Vec<usize> = headers
        .iter()
        .filter_map(|h| h.shard.as_deref().and_then(|s| Shard::parse(s).ok()))
        .map(|s| s.n)
        .collect();
    let n_shares = shares
        .first()
        .copied()
        .filter(|n| shares.iter().all(|m| m == n));
    let mut done: BTreeMap<usize, PointRecord> = BTreeMap::new();
    let mut inputs: Vec<PathBuf> = dirs.to_vec();
    if out.join(store::HEADER).exists() && !dirs.iter().any(|d| same_dir(d, out)) {
        inputs.push(out.to_path_buf());
    }
    for d in &inputs {
        if d.as_path() == out {
            let h = Header::read(d)?;
            if h.fingerprint != whole.fingerprint || h.shard.is_some() {
                return Err(SweepError::Mismatch {
                    dir: d.display().to_string(),
                    found: format!(
                        "'{}' (fingerprint {}{})",
                        h.name,
                        h.fingerprint,
                        h.shard.map_or(String::new(), |s| format!(", share {s}"))
                    ),
                    expected: format!(
                        "the whole sweep '{}' (fingerprint {})",
                        whole.name, whole.fingerprint
                    ),
                });
            }
        }
        let (recs, _, _) = store::read_journal(&d.join(JOURNAL), |i| i < whole.points)?;
        for (i, r) in recs {
            done.entry(i).or_insert(r);
        }
    }
    let missing: Vec<MissingPoint> = (0..whole.points)
        .filter(|i| !done.contains_key(i))
        .map(|index| MissingPoint {
            index,
            parameters: axis_values
                .as_ref()
                .map(|v| point_parameters(&whole.axes, v, index))
                .unwrap_or_default(),
            shard: n_shares.map(|n| Shard::of_point(index, n)),
        })
        .collect();
    std::fs::create_dir_all(out).map_err(|e| SweepError::Io {
        path: out.display().to_string(),
        reason: e.to_string(),
    })?;
    let _lock = store::DirLock::take(out)?;
    let text = serde_json::to_string_pretty(&whole).unwrap_or_default();
    store::write_atomic(&out.join(store::HEADER), format!("{text}\n").as_bytes())?;
    let journal: String = done.values().map(store::journal_line).collect();
    store::write_atomic(&out.join(JOURNAL), journal.as_bytes())?;
    let found = done.len();
    let table = if missing.is_empty() {
        let t = Table::from_records(done.into_values());
        store::write_atomic(&out.join(TABLE), t.to_csv().as_bytes())?;
        Some(t)
    } else {
        // A stale table of an earlier merge would claim a complete sweep.
        let _ = std::fs::remove_file(out.join(TABLE));
        None
    };
    Ok(MergeReport {
        header: whole,
        found,
        missing,
        table,
    })
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// (axis, value) of point `i` (row-major, last axis fastest; [`super::Plan::indices`]).
fn point_parameters(axes: &[String], values: &[Vec<f64>], mut i: usize) -> Vec<(String, f64)> {
    if axes.len() != values.len() || values.iter().any(|v| v.is_empty()) {
        return Vec::new();
    }
    let mut out = vec![(String::new(), 0.0); axes.len()];
    for k in (0..axes.len()).rev() {
        let n = values[k].len();
        out[k] = (axes[k].clone(), values[k][i % n]);
        i /= n;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_are_disjoint_and_cover_every_point() {
        let shares: Vec<Shard> = (1..=4)
            .map(|k| Shard::parse(&format!("{k}/4")).unwrap())
            .collect();
        for i in 0..103 {
            let owners: Vec<usize> = shares
                .iter()
                .filter(|s| s.contains(i))
                .map(|s| s.k)
                .collect();
            assert_eq!(owners, vec![i % 4 + 1], "point {i}");
            assert_eq!(Shard::of_point(i, 4).k, owners[0]);
        }
    }

    #[test]
    fn bad_shares_name_the_value_and_the_rule() {
        for bad in ["", "3", "0/2", "3/2", "1/0", "x/2", "-1/2"] {
            let e = Shard::parse(bad).unwrap_err();
            assert_eq!(e.path, "--shard");
            assert_eq!(e.value, format!("\"{bad}\""));
            assert!(e.rule.starts_with("must be K/N"), "{e}");
        }
        assert_eq!(Shard::parse(" 2 / 5 ").unwrap(), Shard { k: 2, n: 5 });
    }

    #[test]
    fn point_parameters_are_row_major_last_axis_fastest() {
        let axes = vec!["a".to_string(), "b".to_string()];
        let v = vec![vec![1.0, 2.0, 3.0], vec![10.0, 20.0]];
        assert_eq!(
            point_parameters(&axes, &v, 3),
            vec![("a".into(), 2.0), ("b".into(), 20.0)]
        );
    }
}
