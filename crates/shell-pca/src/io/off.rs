//! OFF reader (`OFF`, also `COFF`/`NOFF` headers with extra per-vertex
//! columns ignored; `#` comments).

use std::path::Path;

use super::error::MeshError;
use super::mesh::PolygonMesh;

/// Non-empty lines with their 1-based numbers, comments removed.
struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            lines: text.lines().enumerate(),
        }
    }

    /// The next non-empty line's tokens (OFF puts one record on a line).
    fn next_line(&mut self) -> Option<(usize, std::str::SplitWhitespace<'a>)> {
        for (k, l) in self.lines.by_ref() {
            let content = l.split('#').next().unwrap_or("");
            if !content.trim().is_empty() {
                return Some((k + 1, content.split_whitespace()));
            }
        }
        None
    }
}

/// Parses OFF text.
pub fn parse_off(text: &str, path: &Path) -> Result<PolygonMesh, MeshError> {
    let syntax = |line: usize, message: String| MeshError::Syntax {
        path: path.to_path_buf(),
        line,
        message,
    };
    let truncated = |message: String| MeshError::Truncated {
        path: path.to_path_buf(),
        message,
    };
    let mut t = Tokens::new(text);
    let (line, mut first) = t
        .next_line()
        .ok_or_else(|| truncated("no OFF header".into()))?;
    let head = first.next().unwrap_or("");
    if !head.ends_with("OFF") {
        return Err(syntax(
            line,
            format!("expected an OFF header, found {head:?}"),
        ));
    }
    // Counts may follow the header on the same line.
    let mut counts: Vec<&str> = first.collect();
    let mut count_line = line;
    if counts.is_empty() {
        let (l, rest) = t
            .next_line()
            .ok_or_else(|| truncated("no vertex/face counts after the header".into()))?;
        count_line = l;
        counts = rest.collect();
    }
    let parse_count = |s: Option<&&str>, what: &str| -> Result<usize, MeshError> {
        s.and_then(|s| s.parse().ok())
            .ok_or_else(|| syntax(count_line, format!("bad {what} count")))
    };
    let nv = parse_count(counts.first(), "vertex")?;
    let nf = parse_count(counts.get(1), "face")?;

    let mut positions = Vec::with_capacity(3 * nv);
    for i in 0..nv {
        let (line, mut tok) = t
            .next_line()
            .ok_or_else(|| truncated(format!("file ends after {i} of {nv} vertices")))?;
        for axis in ["x", "y", "z"] {
            let s = tok
                .next()
                .ok_or_else(|| syntax(line, format!("vertex {i} has no {axis} coordinate")))?;
            positions.push(
                s.parse::<f64>()
                    .map_err(|_| syntax(line, format!("bad {axis} coordinate {s:?}")))?,
            );
        }
    }
    let mut polygons = Vec::with_capacity(nf);
    for f in 0..nf {
        let (line, mut tok) = t
            .next_line()
            .ok_or_else(|| truncated(format!("file ends after {f} of {nf} faces")))?;
        let k: usize = tok
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| syntax(line, format!("face {f} has no corner count")))?;
        let mut poly = Vec::with_capacity(k);
        for _ in 0..k {
            let s = tok
                .next()
                .ok_or_else(|| syntax(line, format!("face {f} has fewer than {k} corners")))?;
            poly.push(
                s.parse::<usize>()
                    .map_err(|_| syntax(line, format!("bad vertex index {s:?}")))?,
            );
        }
        polygons.push(poly);
    }
    Ok(PolygonMesh {
        positions,
        polygons,
    })
}
