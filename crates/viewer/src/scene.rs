//! A loaded model and the shapes the viewer shows from it.
//!
//! Shapes are *scrubbed*, never solved: along mode `k` at `t` (in σ units)
//! the shape is read from the model's stored mode paths, interpolated
//! linearly between the two stored frames around `t`. Several non-zero
//! modes add their offsets from the mean,
//! `X(t) = X̂ + Σ_k (P_k(t_k) − X̂)`, which is exact for linear paths and, for
//! shot paths, exact along one mode at a time (the usual way of looking at
//! them).
//!
//! Outside the stored range a linear path is still exact
//! (`X̂ + t σ_k W_k`); a shot path is held at its last stored frame and
//! the shape says so ([`ShapeStatus::clamped`]). Modes without stored paths
//! are shown linearly.

use std::path::Path;

use shell_energy::{ShellEnergy, Topology};
use shell_pca::model::{ModelKind, ShapeModel, file::ModelFileError};

/// Which stored path a mode is scrubbed along.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PathKind {
    /// `X̂ + t σ_k W_k`.
    #[default]
    Linear,
    /// The shot (nonlinear, `EXP`) path, where the model stores one.
    Shot,
}

impl PathKind {
    /// Lower-case name (`linear`, `shot`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Shot => "shot",
        }
    }
}

/// What [`LoadedModel::shape_into`] could and could not show exactly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ShapeStatus {
    /// A shot path was asked for a mode the model stores no shot path of,
    /// so that mode was shown linearly.
    pub linear_fallback: bool,
    /// A coefficient lay outside the stored shot range and was held at the
    /// end frame.
    pub clamped: bool,
    /// A stored shot frame used was not reached by the shooting (it repeats
    /// the last reached one).
    pub unreached: bool,
}

/// A shape model ready for display: the model, its energy (for the colour
/// maps, reference = the mean) and the mean's reference face areas.
pub struct LoadedModel {
    /// Name shown in the UI (file name or "demo").
    pub name: String,
    /// The model as read from its file.
    pub model: ShapeModel,
    /// `W[X̂, ·]` with the model's material.
    pub energy: ShellEnergy,
    /// `|T̄|` of each face of the mean.
    pub face_areas: Vec<f64>,
    /// `σ_k` of each mode.
    pub sigmas: Vec<f64>,
}

/// Why a file could not be opened in the viewer.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The model file could not be read.
    #[error(transparent)]
    Model(#[from] ModelFileError),
    /// The model's faces do not form a valid mesh.
    #[error("{name}: {source}")]
    Topology {
        /// The model's name.
        name: String,
        /// Why.
        source: shell_energy::TopologyError,
    },
    /// A mesh or mesh set could not be read.
    #[error(transparent)]
    Mesh(#[from] shell_pca::io::MeshError),
    /// A model could not be built from a mesh set.
    #[error("{path}: {source}")]
    Build {
        /// The set.
        path: String,
        /// Why.
        source: shell_pca::model::ModelError,
    },
}

impl LoadedModel {
    /// Wraps a model (validating its faces).
    pub fn new(name: impl Into<String>, model: ShapeModel) -> Result<Self, OpenError> {
        let name = name.into();
        let n = model.mean.len() / 3;
        let topology = Topology::new(n, &model.faces).map_err(|source| OpenError::Topology {
            name: name.clone(),
            source,
        })?;
        let face_areas = shell_energy::geometry::face_areas(&topology, &model.mean);
        let sigmas = model.sigmas();
        let energy = ShellEnergy::new(topology, model.params);
        Ok(Self {
            name,
            model,
            energy,
            face_areas,
            sigmas,
        })
    }

    /// Reads a model file's bytes (`name` names it in errors and the UI).
    pub fn from_bytes(name: &str, bytes: Vec<u8>) -> Result<Self, OpenError> {
        let model = shell_pca::model::file::load_model_from_bytes(bytes, Path::new(name))?;
        Self::new(display_name(name), model)
    }

    /// "Shell" or "Euclidean".
    pub fn kind_label(&self) -> &'static str {
        match self.model.kind {
            ModelKind::Shell => "Shell PCA",
            ModelKind::Euclidean => "Euclidean PCA",
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.model.mean.len() / 3
    }

    /// Number of modes.
    pub fn mode_count(&self) -> usize {
        self.model.modes.len()
    }

    /// Whether mode `k` has a stored shot path.
    pub fn has_shot_path(&self, k: usize) -> bool {
        self.model
            .mode_paths
            .as_ref()
            .is_some_and(|p| p.shot.is_some() && k < p.linear.len())
    }

    /// The stored range `[t_min, t_max]` (σ units), if any paths are stored.
    pub fn stored_range(&self) -> Option<(f64, f64)> {
        let p = self.model.mode_paths.as_ref()?;
        Some((*p.sigma_values.first()?, *p.sigma_values.last()?))
    }

    /// Writes the shape at coefficients `t` (σ units, one per mode; missing
    /// entries are 0) along `kind` paths into `out` (resized to `3n`; no
    /// allocation once it has that capacity).
    pub fn shape_into(&self, t: &[f64], kind: PathKind, out: &mut Vec<f64>) -> ShapeStatus {
        let mean = &self.model.mean;
        out.clear();
        out.extend_from_slice(mean);
        let mut status = ShapeStatus::default();
        for (k, &tk) in t.iter().enumerate().take(self.mode_count()) {
            if tk == 0.0 {
                continue;
            }
            let shot = match (kind, self.model.mode_paths.as_ref()) {
                (PathKind::Shot, Some(p)) if self.has_shot_path(k) => p.shot.as_ref().map(|s| {
                    (
                        &p.sigma_values,
                        &s[k],
                        p.shot_converged.as_ref().map(|c| &c[k]),
                    )
                }),
                _ => None,
            };
            match shot {
                Some((values, frames, reached)) => {
                    let (j, w, clamped) = bracket(values, tk);
                    status.clamped |= clamped;
                    if let Some(reached) = reached {
                        let used_right = w > 0.0;
                        status.unreached |= !reached[j] || (used_right && !reached[j + 1]);
                    }
                    let a = &frames[j];
                    let b = &frames[(j + 1).min(frames.len() - 1)];
                    for (i, o) in out.iter_mut().enumerate() {
                        *o += (1.0 - w) * a[i] + w * b[i] - mean[i];
                    }
                }
                None => {
                    status.linear_fallback |= kind == PathKind::Shot;
                    let s = tk * self.sigmas[k];
                    for (o, w) in out.iter_mut().zip(&self.model.modes[k]) {
                        *o += s * w;
                    }
                }
            }
        }
        status
    }
}

/// `(j, w, clamped)` with `t ≈ (1 − w) values[j] + w values[j + 1]`, `t`
/// clamped to the range of the ascending `values`.
pub fn bracket(values: &[f64], t: f64) -> (usize, f64, bool) {
    let last = values.len() - 1;
    if values.len() < 2 || t <= values[0] {
        return (0, 0.0, t < values[0]);
    }
    if t >= values[last] {
        return (last - 1, 1.0, t > values[last]);
    }
    let j = values
        .partition_point(|&v| v <= t)
        .saturating_sub(1)
        .min(last - 1);
    let w = (t - values[j]) / (values[j + 1] - values[j]);
    (j, w, false)
}

/// The file name of `path` (without folders), for the UI.
pub fn display_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map_or_else(|| path.to_string(), |n| n.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bracket_interpolates_and_clamps() {
        let v = [-2.0, -1.0, 0.0, 1.0, 2.0];
        assert_eq!(bracket(&v, 0.0), (2, 0.0, false));
        let (j, w, c) = bracket(&v, 0.25);
        assert_eq!((j, c), (2, false));
        assert!((w - 0.25).abs() < 1e-15);
        let (j, w, c) = bracket(&v, -1.5);
        assert_eq!((j, c), (0, false));
        assert!((w - 0.5).abs() < 1e-15);
        assert_eq!(bracket(&v, 2.0), (3, 1.0, false));
        assert_eq!(bracket(&v, 3.0), (3, 1.0, true));
        assert_eq!(bracket(&v, -3.0), (0, 0.0, true));
    }
}
