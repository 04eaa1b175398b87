//! PLY reader (ASCII, binary little- and big-endian; any scalar type for the
//! vertex coordinates; any integer types for face lists) and binary writer.
//!
//! Hand-written rather than `ply-rs` (unmaintained since 2020): errors here
//! name the header line or the byte offset where a file is malformed or
//! truncated, and unknown elements and properties are skipped exactly.

use std::io::Write;
use std::path::Path;

use super::error::MeshError;
use super::mesh::PolygonMesh;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLittle,
    BinaryBig,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar {
        name: String,
        ty: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// Where the wanted data sits among the header's elements and properties.
#[derive(Clone, Copy)]
struct Layout<'a> {
    vertex_el: usize,
    face_el: Option<usize>,
    xyz: [usize; 3],
    face_list: Option<usize>,
    vertex_count: usize,
    path: &'a Path,
}

/// Reads binary scalars with offsets for error messages.
struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    big: bool,
}

impl Cursor<'_> {
    fn read(&mut self, ty: Scalar) -> Option<f64> {
        let n = ty.size();
        let b = self.data.get(self.pos..self.pos + n)?;
        self.pos += n;
        let mut buf = [0u8; 8];
        buf[..n].copy_from_slice(b);
        if self.big {
            buf[..n].reverse();
        }
        Some(match ty {
            Scalar::I8 => buf[0] as i8 as f64,
            Scalar::U8 => buf[0] as f64,
            Scalar::I16 => i16::from_le_bytes([buf[0], buf[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([buf[0], buf[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(buf),
        })
    }
}

/// Parses a PLY file's bytes.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<PolygonMesh, MeshError> {
    let syntax = |line: usize, message: String| MeshError::Syntax {
        path: path.to_path_buf(),
        line,
        message,
    };
    // Header: ASCII lines up to and including "end_header".
    let mut pos = 0;
    let mut line_no = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|k| pos + k)
            .ok_or_else(|| MeshError::Truncated {
                path: path.to_path_buf(),
                message: format!("header has no end_header (ends at line {})", line_no + 1),
            })?;
        line_no += 1;
        let line = std::str::from_utf8(&bytes[pos..end])
            .map_err(|_| syntax(line_no, "header line is not text".into()))?
            .trim_end_matches('\r');
        pos = end + 1;
        let mut tok = line.split_whitespace();
        let key = tok.next().unwrap_or("");
        if line_no == 1 {
            if key != "ply" {
                return Err(syntax(
                    1,
                    "not a PLY file (first line is not \"ply\")".into(),
                ));
            }
            continue;
        }
        match key {
            "format" => {
                format = Some(match tok.next() {
                    Some("ascii") => Format::Ascii,
                    Some("binary_little_endian") => Format::BinaryLittle,
                    Some("binary_big_endian") => Format::BinaryBig,
                    other => return Err(syntax(line_no, format!("unknown format {other:?}"))),
                });
            }
            "comment" | "obj_info" | "" => {}
            "element" => {
                let name = tok.next().unwrap_or("").to_string();
                let count = tok
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| syntax(line_no, format!("element {name:?} has no count")))?;
                elements.push(Element {
                    name,
                    count,
                    properties: Vec::new(),
                });
            }
            "property" => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| syntax(line_no, "property before any element".into()))?;
                let t1 = tok.next().unwrap_or("");
                let prop = if t1 == "list" {
                    let count = tok.next().and_then(Scalar::parse);
                    let item = tok.next().and_then(Scalar::parse);
                    let name = tok.next().unwrap_or("").to_string();
                    match (count, item) {
                        (Some(count), Some(item)) if count.is_integer() => {
                            Property::List { name, count, item }
                        }
                        _ => return Err(syntax(line_no, "bad list property types".into())),
                    }
                } else {
                    let ty = Scalar::parse(t1)
                        .ok_or_else(|| syntax(line_no, format!("unknown property type {t1:?}")))?;
                    Property::Scalar {
                        name: tok.next().unwrap_or("").to_string(),
                        ty,
                    }
                };
                el.properties.push(prop);
            }
            "end_header" => break,
            other => return Err(syntax(line_no, format!("unknown header keyword {other:?}"))),
        }
    }
    let format = format.ok_or_else(|| syntax(line_no, "no format line in the header".into()))?;

    // Which properties we need.
    let vertex_el = elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| syntax(line_no, "no vertex element".into()))?;
    let face_el = elements.iter().position(|e| e.name == "face");
    let mut xyz = [usize::MAX; 3];
    for (k, p) in elements[vertex_el].properties.iter().enumerate() {
        if let Property::Scalar { name, .. } = p {
            match name.as_str() {
                "x" => xyz[0] = k,
                "y" => xyz[1] = k,
                "z" => xyz[2] = k,
                _ => {}
            }
        }
    }
    if xyz.contains(&usize::MAX) {
        return Err(syntax(line_no, "vertex element lacks x, y or z".into()));
    }
    let face_list = match face_el {
        Some(f) => Some(
            elements[f]
                .properties
                .iter()
                .position(|p| {
                    matches!(p, Property::List { name, .. }
                        if name == "vertex_indices" || name == "vertex_index")
                })
                .ok_or_else(|| syntax(line_no, "face element lacks vertex_indices".into()))?,
        ),
        None => None,
    };

    let layout = Layout {
        vertex_el,
        face_el,
        xyz,
        face_list,
        vertex_count: elements[vertex_el].count,
        path,
    };
    let mut positions = Vec::new();
    let mut polygons = Vec::new();
    match format {
        Format::Ascii => {
            let text = std::str::from_utf8(&bytes[pos..]).map_err(|e| MeshError::Binary {
                path: path.to_path_buf(),
                offset: (pos + e.valid_up_to()) as u64,
                message: "ASCII PLY body is not text".into(),
            })?;
            let mut lines = text
                .lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty());
            for (ei, el) in elements.iter().enumerate() {
                for item in 0..el.count {
                    let (k, l) = lines.next().ok_or_else(|| MeshError::Truncated {
                        path: path.to_path_buf(),
                        message: format!(
                            "file ends after {item} of {} {} records",
                            el.count, el.name
                        ),
                    })?;
                    let line = line_no + k + 1;
                    let mut tok = l.split_whitespace();
                    let mut next = |what: &str| -> Result<f64, MeshError> {
                        let s = tok.next().ok_or_else(|| {
                            syntax(line, format!("{} {item}: missing {what}", el.name))
                        })?;
                        s.parse::<f64>().map_err(|_| {
                            syntax(line, format!("{} {item}: bad {what} {s:?}", el.name))
                        })
                    };
                    read_record(
                        el,
                        ei,
                        &layout,
                        &mut |_ty, what| next(what),
                        &mut positions,
                        &mut polygons,
                    )?;
                }
            }
        }
        Format::BinaryLittle | Format::BinaryBig => {
            let mut c = Cursor {
                data: bytes,
                pos,
                big: format == Format::BinaryBig,
            };
            for (ei, el) in elements.iter().enumerate() {
                for item in 0..el.count {
                    let start = c.pos;
                    let mut read_scalar = |ty: Scalar| -> Result<f64, MeshError> {
                        c.read(ty).ok_or_else(|| MeshError::Truncated {
                            path: path.to_path_buf(),
                            message: format!(
                                "file ends at byte {} inside {} {item} of {} (record starts at byte {start})",
                                bytes.len(),
                                el.name,
                                el.count
                            ),
                        })
                    };
                    read_record(
                        el,
                        ei,
                        &layout,
                        &mut |ty, _what| read_scalar(ty),
                        &mut positions,
                        &mut polygons,
                    )?;
                }
            }
        }
    }
    Ok(PolygonMesh {
        positions,
        polygons,
    })
}

/// Reads one record property by property through `value(type, what)`,
/// keeping vertex coordinates and face index lists.
fn read_record(
    el: &Element,
    ei: usize,
    layout: &Layout<'_>,
    value: &mut dyn FnMut(Scalar, &str) -> Result<f64, MeshError>,
    positions: &mut Vec<f64>,
    polygons: &mut Vec<Vec<usize>>,
) -> Result<(), MeshError> {
    let Layout {
        vertex_el,
        face_el,
        xyz,
        face_list,
        vertex_count,
        path,
    } = *layout;
    let mut coords = [0.0; 3];
    for (pi, p) in el.properties.iter().enumerate() {
        match p {
            Property::Scalar { ty, name } => {
                let v = value(*ty, name)?;
                if ei == vertex_el {
                    for a in 0..3 {
                        if xyz[a] == pi {
                            coords[a] = v;
                        }
                    }
                }
            }
            Property::List { count, item, name } => {
                let n = value(*count, "list count")?;
                let keep = Some(ei) == face_el && Some(pi) == face_list;
                let mut poly = Vec::with_capacity(if keep { (n as usize).min(64) } else { 0 });
                for _ in 0..n as usize {
                    let v = value(*item, name)?;
                    if keep {
                        if v < 0.0 || v >= vertex_count as f64 {
                            return Err(MeshError::IndexOutOfRange {
                                path: path.to_path_buf(),
                                face: polygons.len(),
                                vertex: v as i64,
                                vertex_count,
                            });
                        }
                        poly.push(v as usize);
                    }
                }
                if keep {
                    polygons.push(poly);
                }
            }
        }
    }
    if ei == vertex_el {
        positions.extend_from_slice(&coords);
    }
    Ok(())
}

/// Writes a binary little-endian PLY (double coordinates, `uchar`/`int` face lists).
pub(crate) fn write_ply_to(
    w: &mut impl Write,
    positions: &[f64],
    faces: &[[usize; 3]],
) -> std::io::Result<()> {
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment written by shellpca\n\
         element vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        positions.len() / 3,
        faces.len()
    )?;
    let mut buf = Vec::with_capacity(positions.len() * 8 + faces.len() * 13);
    for v in positions {
        buf.extend_from_slice(&v.to_le_bytes());
    }
    for f in faces {
        buf.push(3u8);
        for &i in f {
            buf.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    w.write_all(&buf)
}
