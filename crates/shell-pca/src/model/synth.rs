//! Using a model: synthesis from coefficients, projection and
//! reconstruction, sampling, and the stored mode paths.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use shell_energy::{ShellEnergy, Topology};

use super::{Metric, ModelError, ShapeModel, Tangents, displacement};
use crate::align::align_to;
use crate::geodesic::{Exp2Options, GeodesicError, discrete_exp, discrete_log};

/// Units of coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    /// Multiples of the mode's standard deviation `σ_k = sqrt(λ_k/m)`.
    Sigma,
    /// Raw coefficients `c_k` of `V = Σ c_k W_k` (metric units).
    Raw,
}

/// How a tangent vector becomes a shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Synthesis {
    /// `X̂ + V`.
    Linear,
    /// `EXP^K_X̂(V)` with `steps = K` (geodesic shooting).
    Shot {
        /// Number of shooting steps `K ≥ 1`.
        steps: usize,
        /// Settings of each `Exp2` solve.
        exp2: Exp2Options,
    },
}

impl ShapeModel {
    /// `V = Σ_k c_k W_k` for coefficients of the first `coefficients.len()`
    /// modes.
    pub fn tangent(&self, coefficients: &[f64], units: Units) -> Result<Vec<f64>, ModelError> {
        if coefficients.len() > self.mode_count() {
            return Err(ModelError::Dimension(format!(
                "{} coefficients for a model with {} modes",
                coefficients.len(),
                self.mode_count()
            )));
        }
        let sigmas = self.sigmas();
        let mut v = vec![0.0; self.mean.len()];
        for (k, &c) in coefficients.iter().enumerate() {
            let c = match units {
                Units::Sigma => c * sigmas[k],
                Units::Raw => c,
            };
            for (a, w) in v.iter_mut().zip(&self.modes[k]) {
                *a += c * w;
            }
        }
        Ok(v)
    }

    /// The shape of a tangent vector `v` at the mean.
    pub fn shape_of(
        &self,
        energy: &ShellEnergy,
        v: &[f64],
        synthesis: &Synthesis,
    ) -> Result<Vec<f64>, ModelError> {
        match synthesis {
            Synthesis::Linear => Ok(self.mean.iter().zip(v).map(|(a, b)| a + b).collect()),
            Synthesis::Shot { steps, exp2 } => {
                let path = discrete_exp(energy, &self.mean, v, *steps, exp2, |_, _| {})?;
                Ok(path.end().to_vec())
            }
        }
    }

    /// The shape with `coefficients` (first modes) in `units`.
    pub fn synthesize(
        &self,
        energy: &ShellEnergy,
        coefficients: &[f64],
        units: Units,
        synthesis: &Synthesis,
    ) -> Result<Vec<f64>, ModelError> {
        let v = self.tangent(coefficients, units)?;
        self.shape_of(energy, &v, synthesis)
    }

    /// Projects `shape` onto the first `modes` modes:
    /// [`Self::tangent_of`], then [`Self::project_tangent`].
    pub fn project(
        &self,
        energy: &ShellEnergy,
        metric: &Metric,
        shape: &[f64],
        modes: usize,
    ) -> Result<Projection, ModelError> {
        let (aligned, u) = self.tangent_of(energy, shape)?;
        self.project_tangent(metric, aligned, &u, modes)
    }

    /// `shape` rigidly aligned to the mean, and its tangent vector `U` at
    /// the mean as the model's ([`Tangents`]): `X − X̂`, or `LOG^K_X̂(X)`
    /// by a geodesic with the model's recorded settings.
    pub fn tangent_of(
        &self,
        energy: &ShellEnergy,
        shape: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        if shape.len() != self.mean.len() {
            return Err(ModelError::Dimension(format!(
                "the shape has {} coordinates, the model {}",
                shape.len(),
                self.mean.len()
            )));
        }
        let aligned = align_to(shape, &self.mean);
        let u = match self.tangents {
            Tangents::Displacements => displacement(&aligned, &self.mean),
            Tangents::Logarithms(settings) => {
                let options = settings.geodesic_options();
                discrete_log(energy, &self.mean, &aligned, &options, |_, _| {})
                    .map_err(|e| ModelError::ProjectedLogarithm(Box::new(e)))?
                    .0
            }
        };
        Ok((aligned, u))
    }

    /// The projection of tangent vector `u` (of the shape `aligned`) onto
    /// the first `modes` modes: `c_k = g(W_k, U)`, `P U = Σ c_k W_k`.
    pub fn project_tangent(
        &self,
        metric: &Metric,
        aligned: Vec<f64>,
        u: &[f64],
        modes: usize,
    ) -> Result<Projection, ModelError> {
        if u.len() != self.mean.len() {
            return Err(ModelError::Dimension(format!(
                "the tangent vector has {} coordinates, the model {}",
                u.len(),
                self.mean.len()
            )));
        }
        let k = modes.min(self.mode_count());
        let gu = metric.apply(u);
        let coefficients: Vec<f64> = self.modes[..k].iter().map(|w| super::dot(w, &gu)).collect();
        let tangent = self.tangent(&coefficients, Units::Raw)?;
        Ok(Projection {
            aligned,
            coefficients,
            tangent,
        })
    }

    /// `n` coefficient vectors (all kept modes, raw units) drawn from
    /// `N(0, λ_k/m)` with a seeded generator.
    pub fn sample_coefficients(&self, n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = StdRng::seed_from_u64(seed);
        let sigmas = self.sigmas();
        (0..n)
            .map(|_| {
                sigmas
                    .iter()
                    .map(|s| {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        s * z
                    })
                    .collect()
            })
            .collect()
    }

    /// Mode paths for the first `options.modes` modes (see [`ModePaths`]).
    pub fn compute_mode_paths(
        &self,
        energy: &ShellEnergy,
        options: &ModePathOptions,
        mut progress: impl FnMut(usize, &str),
    ) -> Result<ModePaths, ModelError> {
        // `progress(mode, message)`: after each mode's linear path, each
        // shooting step and each side.
        let modes = options.modes.min(self.mode_count());
        let f = options.frames_per_side.max(1);
        let sigma_values: Vec<f64> = (0..=2 * f)
            .map(|j| options.max_sigma * (j as f64 - f as f64) / f as f64)
            .collect();
        let sigmas = self.sigmas();
        let mut linear = Vec::with_capacity(modes);
        let mut shot = Vec::with_capacity(modes);
        let mut shot_converged = Vec::with_capacity(modes);
        for k in 0..modes {
            let frames: Vec<Vec<f64>> = sigma_values
                .iter()
                .map(|t| {
                    self.mean
                        .iter()
                        .zip(&self.modes[k])
                        .map(|(x, w)| x + t * sigmas[k] * w)
                        .collect()
                })
                .collect();
            progress(k, "linear");
            if options.shot {
                // Frame j of EXP^{FS}_X̂(±max σ W_k) after jS steps is
                // EXP^{jS}_X̂(±j (max σ / F) W_k): one shot per side gives every
                // frame of that side.
                let s = options.steps_per_frame.max(1);
                let mut frames_shot = vec![Vec::new(); 2 * f + 1];
                let mut ok = vec![false; 2 * f + 1];
                frames_shot[f] = self.mean.clone();
                ok[f] = true;
                for sign in [-1.0, 1.0] {
                    let v: Vec<f64> = self.modes[k]
                        .iter()
                        .map(|w| sign * options.max_sigma * sigmas[k] * w)
                        .collect();
                    let path =
                        match discrete_exp(energy, &self.mean, &v, f * s, &options.exp2, |_, _| {})
                        {
                            Ok(p) => p.frames,
                            Err(GeodesicError::Exp2NotConverged { frames, .. }) => frames,
                            Err(e) => return Err(e.into()),
                        };
                    for j in 1..=f {
                        let idx = if sign > 0.0 { f + j } else { f - j };
                        if let Some(x) = path.get(j * s) {
                            frames_shot[idx] = x.clone();
                            ok[idx] = true;
                        } else {
                            // Not reached: keep the last stored frame that was.
                            let last = path.len().saturating_sub(1) / s * s;
                            frames_shot[idx] =
                                path.get(last).cloned().unwrap_or_else(|| self.mean.clone());
                        }
                    }
                }
                progress(k, "shot");
                shot.push(frames_shot);
                shot_converged.push(ok);
            }
            linear.push(frames);
        }
        Ok(ModePaths {
            sigma_values,
            linear,
            shot: options.shot.then_some(shot),
            shot_converged: options.shot.then_some(shot_converged),
        })
    }
}

/// A shape projected onto a model.
#[derive(Debug, Clone)]
pub struct Projection {
    /// The shape rigidly aligned to the mean.
    pub aligned: Vec<f64>,
    /// `c_k = g(W_k, U)` for the modes used.
    pub coefficients: Vec<f64>,
    /// `P U = Σ c_k W_k`.
    pub tangent: Vec<f64>,
}

/// Settings of [`ShapeModel::compute_mode_paths`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModePathOptions {
    /// How many leading modes.
    pub modes: usize,
    /// Frames run from `−max_sigma σ_k` to `+max_sigma σ_k`.
    pub max_sigma: f64,
    /// Frames on each side of the mean (the path has `2F + 1`).
    pub frames_per_side: usize,
    /// `Exp2` steps per stored frame `S` (each side is shot in `F · S`
    /// steps): the first step of `EXP` is the linear `X̂ + v/(FS)`, so
    /// large articulations need more, smaller steps than frames.
    pub steps_per_frame: usize,
    /// Also shoot the nonlinear paths (`EXP`).
    pub shot: bool,
    /// Settings of each `Exp2` solve.
    pub exp2: Exp2Options,
}

impl Default for ModePathOptions {
    fn default() -> Self {
        Self {
            modes: 3,
            max_sigma: 3.0,
            frames_per_side: 6,
            steps_per_frame: 1,
            shot: true,
            exp2: Exp2Options::default(),
        }
    }
}

/// Precomputed frames along the leading modes, for scrubbing without
/// solving anything.
///
/// Frame `j` of mode `k` is at `t_j = sigma_values[j]` (in σ units). The
/// linear frame is `X̂ + t_j σ_k W_k`; the shot frame is
/// `EXP^{|j−F|}_X̂(t_j σ_k W_k)` (every frame of one side comes from one
/// shooting of `F` steps, see [`ShapeModel::compute_mode_paths`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ModePaths {
    /// `2F + 1` frame positions in σ units, ascending, `0` in the middle.
    pub sigma_values: Vec<f64>,
    /// `[mode][frame]` linear shapes.
    pub linear: Vec<Vec<Vec<f64>>>,
    /// `[mode][frame]` shot shapes (a frame the shooting did not reach
    /// repeats the last one it did).
    pub shot: Option<Vec<Vec<Vec<f64>>>>,
    /// `[mode][frame]`: whether the shot frame was reached.
    pub shot_converged: Option<Vec<Vec<bool>>>,
}

/// Where a shot mode path stops on one side of the mean.
///
/// At every stop measured (FAUST 5 and horse frames 1–10, modes 1) a face
/// was collapsing: the membrane metric lets a geodesic shrink a face
/// straight in `√|T|` to zero area at finite length (see
/// [`super::Tangents`]). The last frame reached names the face that has
/// shrunk most.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotStop {
    /// The outermost frame reached on this side (σ units, signed; 0 when
    /// not even the first frame was).
    pub reached_sigma: f64,
    /// The face with the smallest area relative to the mean in that frame,
    /// and that ratio; `None` when no frame but the mean was reached.
    pub smallest_face: Option<(usize, f64)>,
}

impl ModePaths {
    /// For every shot path, its stop on the negative and on the positive
    /// side (`None` where every frame of that side was reached); empty
    /// without shot paths. `topology` and `mean` are the model's.
    pub fn shot_stops(&self, topology: &Topology, mean: &[f64]) -> Vec<[Option<ShotStop>; 2]> {
        let (Some(shot), Some(ok)) = (&self.shot, &self.shot_converged) else {
            return Vec::new();
        };
        let centre = self.sigma_values.len() / 2;
        let areas = shell_energy::geometry::face_areas(topology, mean);
        let smallest = |x: &[f64]| {
            shell_energy::geometry::face_areas(topology, x)
                .iter()
                .zip(&areas)
                .map(|(a, a0)| a / a0)
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        let stop =
            |frames: &[Vec<f64>], reached: &[bool], side: &mut dyn Iterator<Item = usize>| {
                let mut last = centre;
                for j in side {
                    if !reached[j] {
                        let smallest_face = (last != centre)
                            .then(|| frames.get(last).and_then(|x| smallest(x)))
                            .flatten();
                        return Some(ShotStop {
                            reached_sigma: self.sigma_values[last],
                            smallest_face,
                        });
                    }
                    last = j;
                }
                None
            };
        shot.iter()
            .zip(ok)
            .map(|(frames, reached)| {
                [
                    stop(frames, reached, &mut (0..centre).rev()),
                    stop(frames, reached, &mut (centre + 1..self.sigma_values.len())),
                ]
            })
            .collect()
    }
}
