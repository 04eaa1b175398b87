//! Wavefront OBJ reader and writer.
//!
//! Only geometry is read: `v` lines (first three coordinates) and `f` lines
//! (`i`, `i/t`, `i//n`, `i/t/n`, negative indices relative to the end).
//! Vertices keep their file order. Everything else (`vt`, `vn`, groups,
//! materials, smoothing) is ignored.
//!
//! Not `tobj`: it renumbers vertices in order of first use and drops unused
//! ones, which would reorder every exported shape and hide the
//! unreferenced-vertex error, and its errors carry no line number.

use std::io::Write;
use std::path::Path;

use super::error::MeshError;
use super::mesh::PolygonMesh;

/// Parses OBJ text (`path` only names the file in errors).
pub fn parse_obj(text: &str, path: &Path) -> Result<PolygonMesh, MeshError> {
    let syntax = |line: usize, message: String| MeshError::Syntax {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut positions = Vec::new();
    let mut polygons = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let content = raw.split('#').next().unwrap_or("");
        let mut tokens = content.split_whitespace();
        match tokens.next() {
            Some("v") => {
                for axis in ["x", "y", "z"] {
                    let tok = tokens
                        .next()
                        .ok_or_else(|| syntax(line, format!("vertex has no {axis} coordinate")))?;
                    let v: f64 = tok
                        .parse()
                        .map_err(|_| syntax(line, format!("bad {axis} coordinate {tok:?}")))?;
                    positions.push(v);
                }
            }
            Some("f") => {
                let nv = (positions.len() / 3) as i64;
                let mut poly = Vec::new();
                for tok in tokens {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| syntax(line, format!("bad face index {tok:?}")))?;
                    let idx = match i {
                        0 => {
                            return Err(syntax(
                                line,
                                "face index 0 (OBJ indices start at 1)".into(),
                            ));
                        }
                        i if i > 0 => i - 1,
                        i => nv + i,
                    };
                    if idx < 0 {
                        return Err(syntax(
                            line,
                            format!("relative face index {i} before vertex 1"),
                        ));
                    }
                    poly.push(idx as usize);
                }
                polygons.push(poly);
            }
            _ => {}
        }
    }
    Ok(PolygonMesh {
        positions,
        polygons,
    })
}

/// Writes an OBJ (`v` lines with full precision, 1-based `f` lines).
pub(crate) fn write_obj_to(
    w: &mut impl Write,
    positions: &[f64],
    faces: &[[usize; 3]],
) -> std::io::Result<()> {
    writeln!(w, "# written by shellpca")?;
    for p in positions.chunks_exact(3) {
        writeln!(w, "v {} {} {}", p[0], p[1], p[2])?;
    }
    for f in faces {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    Ok(())
}
