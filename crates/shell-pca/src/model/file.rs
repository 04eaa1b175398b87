//! The model file: a versioned `.npz` (a zip of `.npy` arrays, as
//! `numpy.savez` writes) that `numpy.load` reads without pickling.
//!
//! | array | shape | dtype | meaning (units) |
//! |---|---|---|---|
//! | `format_version` | `()` | `<i8` | [`FORMAT_VERSION`] |
//! | `kind` | `()` | `<U` | `"euclidean"` or `"shell"` |
//! | `mean` | `(n, 3)` | `<f8` | the mean shape (input length units) |
//! | `faces` | `(f, 3)` | `<i8` | 0-based vertex indices |
//! | `modes` | `(k, n, 3)` | `<f8` | modes `W_k`, `g(W_k, W_l) = δ_kl` |
//! | `eigenvalues` | `(k,)` | `<f8` | Gram eigenvalues `λ_k` (metric units) |
//! | `variances` | `(k,)` | `<f8` | `λ_k / m`, variance of coefficient `k` |
//! | `coefficients` | `(m, k)` | `<f8` | training coefficients `g(W_k, U_i)` |
//! | `tangents` | `()` | `<U` | `"displacements"` (`U_i = X_i − X̂`) or `"logarithms"` (`U_i = LOG^K_X̂(X_i)`); absent in older files: displacements |
//! | `log_segments` | `()` | `<i8` | `K` of the logarithms (with `"logarithms"` only) |
//! | `log_init` | `()` | `<U` | how their geodesics start (`GeodesicInit::name`) |
//! | `log_average_tolerance`, `log_coarse_level_tolerance`, `log_relative_tolerance`, `log_absolute_tolerance` | `()` | `<f8` | where their solves stop (`log_coarse_level_tolerance` absent in older files, whose coarse levels were solved to `log_relative_tolerance`) |
//! | `log_levels`, `log_coarsest_fraction` | `()` | `<i8`, `<f8` | their multiresolution levels (1: none) |
//! | `training_count` | `()` | `<i8` | `m` |
//! | `dropped` | `()` | `<i8` | numerically zero eigenvalues dropped |
//! | `mu`, `lambda`, `bending_weight` | `()` | `<f8` | material (γ in length²) |
//! | `metric` | `()` | `<U` | the metric in words |
//! | `alignment` | `()` | `<U` | how inputs were aligned to the mean |
//! | `provenance` | `()` | `<U` | inputs and tool version |
//! | `mode_sigmas` | `(F,)` | `<f8` | frame positions of the mode paths (σ units) |
//! | `mode_paths_linear` | `(p, F, n, 3)` | `<f8` | `X̂ + t σ_k W_k` |
//! | `mode_paths_shot` | `(p, F, n, 3)` | `<f8` | `EXP_X̂(t σ_k W_k)` (shell models) |
//! | `mode_paths_shot_converged` | `(p, F)` | `\|b1` | whether each shot frame was reached |
//!
//! The `log_*` arrays after `log_segments` ([`super::LogarithmSettings`])
//! are absent in files written before session 16: those logarithms were
//! solved with the defaults, which loading then assumes.
//!
//! The mode-path arrays are present only when paths were computed (the
//! shot ones only if shot). Loading checks the version, every required
//! array's presence, dtype and shape, and the face indices.

use std::collections::HashMap;
use std::io::{Cursor, Read, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipArchive, ZipWriter};

use super::synth::ModePaths;
use super::{LogarithmSettings, ModelKind, ShapeModel, Tangents};
use crate::geodesic::GeodesicInit;
use shell_energy::ShellParams;

/// The version written by this crate; loading another is an error.
pub const FORMAT_VERSION: i64 = 1;

/// What went wrong reading or writing a model file.
#[derive(Debug, Error)]
pub enum ModelFileError {
    /// The file could not be read or written.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Not a zip archive (or a damaged one).
    #[error("{path}: not a readable .npz archive ({message})")]
    NotNpz {
        /// The file.
        path: PathBuf,
        /// What the zip reader said.
        message: String,
    },
    /// A required array is missing.
    #[error("{path}: array `{name}` is missing")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The array.
        name: String,
    },
    /// An array has the wrong dtype, shape or header.
    #[error("{path}: array `{name}`: {reason}")]
    BadArray {
        /// The file.
        path: PathBuf,
        /// The array.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A format version this crate does not read.
    #[error("{path}: model format version {found}, this build reads version {FORMAT_VERSION}")]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: i64,
    },
    /// The writing side failed.
    #[error("{0}")]
    Write(String),
}

/// One `.npy` array: dtype descriptor, shape and raw little-endian data.
struct NpyArray {
    descr: String,
    shape: Vec<usize>,
    data: Vec<u8>,
}

fn npy_bytes(a: &NpyArray) -> Vec<u8> {
    let shape = match a.shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", a.shape[0]),
        _ => format!(
            "({})",
            a.shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
        a.descr
    );
    // Magic (6) + version (2) + length (2) + header, padded to 64 bytes.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + a.data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(&a.data);
    out
}

fn f64_array(shape: Vec<usize>, values: impl IntoIterator<Item = f64>) -> NpyArray {
    NpyArray {
        descr: "<f8".into(),
        shape,
        data: values.into_iter().flat_map(f64::to_le_bytes).collect(),
    }
}

fn i64_array(shape: Vec<usize>, values: impl IntoIterator<Item = i64>) -> NpyArray {
    NpyArray {
        descr: "<i8".into(),
        shape,
        data: values.into_iter().flat_map(i64::to_le_bytes).collect(),
    }
}

fn text(s: &str) -> NpyArray {
    let chars: Vec<char> = s.chars().collect();
    NpyArray {
        descr: format!("<U{}", chars.len().max(1)),
        shape: vec![],
        data: if chars.is_empty() {
            vec![0; 4]
        } else {
            chars
                .iter()
                .flat_map(|&c| (c as u32).to_le_bytes())
                .collect()
        },
    }
}

/// Parses a `.npy` header and returns the array.
fn parse_npy(bytes: &[u8]) -> Result<NpyArray, String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("not an .npy array (bad magic)".into());
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let header = bytes
        .get(start..start + len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or("truncated or non-text header")?;
    let field = |key: &str| -> Result<&str, String> {
        let k = header
            .find(&format!("'{key}'"))
            .ok_or(format!("header has no '{key}'"))?;
        let rest = header[k + key.len() + 2..].trim_start();
        Ok(rest.strip_prefix(':').unwrap_or(rest).trim_start())
    };
    let descr = field("descr")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|d| d.split('\'').next())
        .ok_or("bad descr")?
        .to_string();
    if field("fortran_order")?.starts_with("True") {
        return Err("Fortran-ordered arrays are not supported".into());
    }
    let shape_text = field("shape")?;
    let close = shape_text.find(')').ok_or("bad shape")?;
    let shape = shape_text[1..close]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| format!("bad shape entry {s:?}"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(NpyArray {
        descr,
        shape,
        data: bytes[start + len..].to_vec(),
    })
}

/// Writes `model` to `path` (atomically: temp file, then rename).
pub fn save_model(model: &ShapeModel, path: &Path) -> Result<(), ModelFileError> {
    let n = model.mean.len() / 3;
    let k = model.mode_count();
    let mut arrays: Vec<(&str, NpyArray)> = vec![
        ("format_version", i64_array(vec![], [FORMAT_VERSION])),
        ("kind", text(model.kind.name())),
        ("mean", f64_array(vec![n, 3], model.mean.iter().copied())),
        (
            "faces",
            i64_array(
                vec![model.faces.len(), 3],
                model.faces.iter().flatten().map(|&v| v as i64),
            ),
        ),
        (
            "modes",
            f64_array(vec![k, n, 3], model.modes.iter().flatten().copied()),
        ),
        (
            "eigenvalues",
            f64_array(vec![k], model.eigenvalues.iter().copied()),
        ),
        ("variances", f64_array(vec![k], model.variances())),
        (
            "coefficients",
            f64_array(
                vec![model.training_count, k],
                model.coefficients.iter().flatten().copied(),
            ),
        ),
        (
            "training_count",
            i64_array(vec![], [model.training_count as i64]),
        ),
        ("dropped", i64_array(vec![], [model.dropped as i64])),
        ("mu", f64_array(vec![], [model.params.mu])),
        ("lambda", f64_array(vec![], [model.params.lambda])),
        (
            "bending_weight",
            f64_array(vec![], [model.params.bending_weight]),
        ),
        (
            "metric",
            text(match model.kind {
                ModelKind::Euclidean => "g(U,V) = U^T V",
                ModelKind::Shell => "g(U,V) = 1/2 U^T d2^2 W[mean, mean] V",
            }),
        ),
        (
            "alignment",
            text(
                "each input rigidly aligned to the mean (Kabsch: rotation + translation, no scaling, no reflection)",
            ),
        ),
        ("provenance", text(&model.provenance)),
        ("tangents", text(model.tangents.name())),
    ];
    if let Tangents::Logarithms(log) = model.tangents {
        arrays.extend([
            ("log_segments", i64_array(vec![], [log.segments as i64])),
            ("log_init", text(log.init.name())),
            (
                "log_average_tolerance",
                f64_array(vec![], [log.average_tolerance]),
            ),
            (
                "log_coarse_level_tolerance",
                f64_array(vec![], [log.coarse_level_tolerance]),
            ),
            (
                "log_relative_tolerance",
                f64_array(vec![], [log.relative_tolerance]),
            ),
            (
                "log_absolute_tolerance",
                f64_array(vec![], [log.absolute_tolerance]),
            ),
            ("log_levels", i64_array(vec![], [log.levels as i64])),
            (
                "log_coarsest_fraction",
                f64_array(vec![], [log.coarsest_fraction]),
            ),
        ]);
    }
    if let Some(p) = &model.mode_paths {
        let frames = p.sigma_values.len();
        let modes = p.linear.len();
        arrays.push((
            "mode_sigmas",
            f64_array(vec![frames], p.sigma_values.clone()),
        ));
        arrays.push((
            "mode_paths_linear",
            f64_array(
                vec![modes, frames, n, 3],
                p.linear.iter().flatten().flatten().copied(),
            ),
        ));
        if let (Some(shot), Some(ok)) = (&p.shot, &p.shot_converged) {
            arrays.push((
                "mode_paths_shot",
                f64_array(
                    vec![modes, frames, n, 3],
                    shot.iter().flatten().flatten().copied(),
                ),
            ));
            arrays.push((
                "mode_paths_shot_converged",
                NpyArray {
                    descr: "|b1".into(),
                    shape: vec![modes, frames],
                    data: ok.iter().flatten().map(|&b| u8::from(b)).collect(),
                },
            ));
        }
    }
    let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Stored)
        .large_file(true);
    for (name, a) in &arrays {
        zip.start_file(format!("{name}.npy"), options)
            .map_err(|e| ModelFileError::Write(e.to_string()))?;
        zip.write_all(&npy_bytes(a))
            .map_err(|e| ModelFileError::Write(e.to_string()))?;
    }
    let bytes = zip
        .finish()
        .map_err(|e| ModelFileError::Write(e.to_string()))?
        .into_inner();
    crate::io::write_atomically(path, |w| w.write_all(&bytes))
        .map_err(|e| ModelFileError::Write(e.to_string()))
}

/// The arrays of an opened file, checked as they are taken.
struct Arrays {
    path: PathBuf,
    arrays: HashMap<String, NpyArray>,
}

impl Arrays {
    fn bad(&self, name: &str, reason: String) -> ModelFileError {
        ModelFileError::BadArray {
            path: self.path.clone(),
            name: name.into(),
            reason,
        }
    }

    fn get(
        &self,
        name: &str,
        descr: &str,
        shape: &[Option<usize>],
    ) -> Result<&NpyArray, ModelFileError> {
        let a = self
            .arrays
            .get(name)
            .ok_or_else(|| ModelFileError::Missing {
                path: self.path.clone(),
                name: name.into(),
            })?;
        if a.descr != descr && !(descr == "<U" && a.descr.starts_with("<U")) {
            return Err(self.bad(name, format!("dtype {}, expected {descr}", a.descr)));
        }
        let fits = a.shape.len() == shape.len()
            && a.shape
                .iter()
                .zip(shape)
                .all(|(s, e)| e.is_none_or(|e| e == *s));
        if !fits {
            let expected: Vec<String> = shape
                .iter()
                .map(|e| e.map_or("*".into(), |e| e.to_string()))
                .collect();
            return Err(self.bad(
                name,
                format!("shape {:?}, expected ({})", a.shape, expected.join(", ")),
            ));
        }
        let count: usize = a.shape.iter().product();
        let width = if descr == "<U" {
            4 * a.descr[2..]
                .parse::<usize>()
                .map_err(|_| self.bad(name, "bad string dtype".into()))?
        } else if descr == "|b1" {
            1
        } else {
            8
        };
        if a.data.len() != count * width {
            return Err(self.bad(
                name,
                format!("{} data bytes, expected {}", a.data.len(), count * width),
            ));
        }
        Ok(a)
    }

    fn f64s(
        &self,
        name: &str,
        shape: &[Option<usize>],
    ) -> Result<(Vec<usize>, Vec<f64>), ModelFileError> {
        let a = self.get(name, "<f8", shape)?;
        let v = a
            .data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect();
        Ok((a.shape.clone(), v))
    }

    fn i64s(
        &self,
        name: &str,
        shape: &[Option<usize>],
    ) -> Result<(Vec<usize>, Vec<i64>), ModelFileError> {
        let a = self.get(name, "<i8", shape)?;
        let v = a
            .data
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect();
        Ok((a.shape.clone(), v))
    }

    fn scalar_f64(&self, name: &str) -> Result<f64, ModelFileError> {
        Ok(self.f64s(name, &[])?.1[0])
    }

    fn scalar_i64(&self, name: &str) -> Result<i64, ModelFileError> {
        Ok(self.i64s(name, &[])?.1[0])
    }

    fn text(&self, name: &str) -> Result<String, ModelFileError> {
        let a = self.get(name, "<U", &[])?;
        a.data
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap_or([0; 4])))
            .take_while(|&u| u != 0)
            .map(|u| char::from_u32(u).ok_or_else(|| self.bad(name, "invalid character".into())))
            .collect()
    }
}

/// The [`LogarithmSettings`] of a `"logarithms"` file: `log_segments`,
/// and each later `log_*` array where present (the defaults where not:
/// files written before they were recorded; but without
/// `log_coarse_level_tolerance`, recorded since session 28, the coarse
/// levels in `K` were solved to the geodesic's own relative tolerance).
fn logarithm_settings(a: &Arrays) -> Result<LogarithmSettings, ModelFileError> {
    let k = a.scalar_i64("log_segments")?;
    let segments = usize::try_from(k)
        .ok()
        .filter(|&k| k >= 1)
        .ok_or_else(|| a.bad("log_segments", format!("{k} < 1")))?;
    let mut log = LogarithmSettings::with_segments(segments);
    let present = |name: &str| a.arrays.contains_key(name);
    if present("log_init") {
        let name = a.text("log_init")?;
        log.init = GeodesicInit::from_name(&name)
            .ok_or_else(|| a.bad("log_init", format!("unknown start {name:?}")))?;
    }
    for (name, value) in [
        ("log_average_tolerance", &mut log.average_tolerance),
        (
            "log_coarse_level_tolerance",
            &mut log.coarse_level_tolerance,
        ),
        ("log_relative_tolerance", &mut log.relative_tolerance),
        ("log_absolute_tolerance", &mut log.absolute_tolerance),
    ] {
        if present(name) {
            let v = a.scalar_f64(name)?;
            if !(v.is_finite() && v >= 0.0) {
                return Err(a.bad(name, format!("{v} is not a tolerance (finite, ≥ 0)")));
            }
            *value = v;
        }
    }
    if !present("log_coarse_level_tolerance") {
        log.coarse_level_tolerance = log.relative_tolerance;
    }
    if present("log_levels") {
        let l = a.scalar_i64("log_levels")?;
        log.levels = usize::try_from(l)
            .ok()
            .filter(|&l| l >= 1)
            .ok_or_else(|| a.bad("log_levels", format!("{l} < 1")))?;
    }
    if present("log_coarsest_fraction") {
        let f = a.scalar_f64("log_coarsest_fraction")?;
        if !(f > 0.0 && f <= 1.0) {
            return Err(a.bad("log_coarsest_fraction", format!("{f} is not in (0, 1]")));
        }
        log.coarsest_fraction = f;
    }
    Ok(log)
}

fn nested(values: &[f64], outer: usize, inner: usize) -> Vec<Vec<f64>> {
    (0..outer)
        .map(|i| values[i * inner..(i + 1) * inner].to_vec())
        .collect()
}

/// Reads a model written by [`save_model`].
pub fn load_model(path: &Path) -> Result<ShapeModel, ModelFileError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|source| ModelFileError::Io {
            path: path.into(),
            source,
        })?;
    load_model_from_bytes(bytes, path)
}

/// Reads a model from the bytes of a model file (a browser's file picker,
/// an embedded asset); `path` only names the source in errors.
pub fn load_model_from_bytes(bytes: Vec<u8>, path: &Path) -> Result<ShapeModel, ModelFileError> {
    let not_npz = |e: zip::result::ZipError| ModelFileError::NotNpz {
        path: path.into(),
        message: e.to_string(),
    };
    let mut zip = ZipArchive::new(Cursor::new(bytes)).map_err(not_npz)?;
    let mut arrays = HashMap::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(not_npz)?;
        let name = entry
            .name()
            .map_err(not_npz)?
            .trim_end_matches(".npy")
            .to_string();
        let mut data = Vec::new();
        entry
            .read_to_end(&mut data)
            .map_err(|e| ModelFileError::NotNpz {
                path: path.into(),
                message: e.to_string(),
            })?;
        let a = parse_npy(&data).map_err(|reason| ModelFileError::BadArray {
            path: path.into(),
            name: name.clone(),
            reason,
        })?;
        arrays.insert(name, a);
    }
    let a = Arrays {
        path: path.into(),
        arrays,
    };
    let version = a.scalar_i64("format_version")?;
    if version != FORMAT_VERSION {
        return Err(ModelFileError::UnsupportedVersion {
            path: path.into(),
            found: version,
        });
    }
    let kind_name = a.text("kind")?;
    let kind = ModelKind::from_name(&kind_name)
        .ok_or_else(|| a.bad("kind", format!("unknown model kind {kind_name:?}")))?;
    let (shape, mean) = a.f64s("mean", &[None, Some(3)])?;
    let n = shape[0];
    let (fshape, faces) = a.i64s("faces", &[None, Some(3)])?;
    let faces: Vec<[usize; 3]> = faces
        .chunks_exact(3)
        .enumerate()
        .map(|(f, c)| {
            let mut out = [0usize; 3];
            for (o, &v) in out.iter_mut().zip(c) {
                if v < 0 || v as usize >= n {
                    return Err(a.bad(
                        "faces",
                        format!("face {f} refers to vertex {v}, the mean has {n}"),
                    ));
                }
                *o = v as usize;
            }
            Ok(out)
        })
        .collect::<Result<_, _>>()?;
    debug_assert_eq!(faces.len(), fshape[0]);
    let (mshape, modes) = a.f64s("modes", &[None, Some(n), Some(3)])?;
    let k = mshape[0];
    let (_, eigenvalues) = a.f64s("eigenvalues", &[Some(k)])?;
    a.f64s("variances", &[Some(k)])?;
    let m = a.scalar_i64("training_count")?;
    let m = usize::try_from(m).map_err(|_| a.bad("training_count", format!("{m} < 0")))?;
    let (_, coefficients) = a.f64s("coefficients", &[Some(m), Some(k)])?;
    let dropped = a.scalar_i64("dropped")?.max(0) as usize;
    let params = ShellParams {
        mu: a.scalar_f64("mu")?,
        lambda: a.scalar_f64("lambda")?,
        bending_weight: a.scalar_f64("bending_weight")?,
    };
    let provenance = a.text("provenance")?;
    let tangents = if a.arrays.contains_key("tangents") {
        match a.text("tangents")?.as_str() {
            "displacements" => Tangents::Displacements,
            "logarithms" => Tangents::Logarithms(logarithm_settings(&a)?),
            other => return Err(a.bad("tangents", format!("unknown tangents {other:?}"))),
        }
    } else {
        Tangents::Displacements
    };
    let mode_paths = if a.arrays.contains_key("mode_paths_linear") {
        let (_, sigma_values) = a.f64s("mode_sigmas", &[None])?;
        let frames = sigma_values.len();
        let (pshape, linear) =
            a.f64s("mode_paths_linear", &[None, Some(frames), Some(n), Some(3)])?;
        let p = pshape[0];
        let split = |v: &[f64]| -> Vec<Vec<Vec<f64>>> {
            (0..p)
                .map(|i| {
                    nested(
                        &v[i * frames * 3 * n..(i + 1) * frames * 3 * n],
                        frames,
                        3 * n,
                    )
                })
                .collect()
        };
        let (shot, shot_converged) = if a.arrays.contains_key("mode_paths_shot") {
            let (_, s) = a.f64s(
                "mode_paths_shot",
                &[Some(p), Some(frames), Some(n), Some(3)],
            )?;
            let ok = a.get("mode_paths_shot_converged", "|b1", &[Some(p), Some(frames)])?;
            let ok: Vec<Vec<bool>> = ok
                .data
                .chunks_exact(frames.max(1))
                .map(|c| c.iter().map(|&b| b != 0).collect())
                .collect();
            (Some(split(&s)), Some(ok))
        } else {
            (None, None)
        };
        Some(ModePaths {
            sigma_values,
            linear: split(&linear),
            shot,
            shot_converged,
        })
    } else {
        None
    };
    Ok(ShapeModel {
        kind,
        faces,
        mean,
        modes: nested(&modes, k, 3 * n),
        eigenvalues,
        training_count: m,
        tangents,
        coefficients: nested(&coefficients, m, k),
        dropped,
        params,
        mean_report: None,
        mean_levels: None,
        mode_paths,
        provenance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arrays(entries: Vec<(&str, NpyArray)>) -> Arrays {
        Arrays {
            path: PathBuf::from("m.npz"),
            arrays: entries
                .into_iter()
                .map(|(n, a)| (n.to_string(), a))
                .collect(),
        }
    }

    #[test]
    fn logarithms_of_files_without_their_settings_were_solved_with_the_defaults() {
        let a = arrays(vec![("log_segments", i64_array(vec![], [6]))]);
        let defaults = LogarithmSettings::with_segments(6);
        // Before `log_coarse_level_tolerance` was recorded, the coarse
        // levels were solved to the geodesic's own tolerance.
        assert!(defaults.coarse_level_tolerance > defaults.relative_tolerance);
        assert_eq!(
            logarithm_settings(&a).unwrap(),
            LogarithmSettings {
                coarse_level_tolerance: defaults.relative_tolerance,
                ..defaults
            }
        );
    }

    #[test]
    fn bad_logarithm_settings_name_their_array() {
        let cases: Vec<(&str, NpyArray)> = vec![
            ("log_segments", i64_array(vec![], [0])),
            ("log_init", text("geodesic-please")),
            ("log_average_tolerance", f64_array(vec![], [f64::NAN])),
            ("log_coarse_level_tolerance", f64_array(vec![], [-1e-3])),
            ("log_relative_tolerance", f64_array(vec![], [-1e-8])),
            ("log_absolute_tolerance", f64_array(vec![], [f64::INFINITY])),
            ("log_levels", i64_array(vec![], [0])),
            ("log_coarsest_fraction", f64_array(vec![], [1.5])),
        ];
        for (bad_name, bad) in cases {
            let mut entries = vec![(bad_name, bad)];
            if bad_name != "log_segments" {
                entries.push(("log_segments", i64_array(vec![], [4])));
            }
            match logarithm_settings(&arrays(entries)) {
                Err(ModelFileError::BadArray { name, .. }) => assert_eq!(name, bad_name),
                other => panic!("{bad_name}: expected BadArray, got {other:?}"),
            }
        }
    }
}
