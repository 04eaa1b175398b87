//! Geodesic shooting: repeated [`Exp2`](super::exp2) steps, and the discrete
//! exponential map `EXP^K_y(v)` (DESIGN §4): `y_0 = y`, `y_1 = y + v/K`, then
//! `K − 1` `Exp2` steps; the result is `y_K`. A negative velocity shoots
//! backwards the same way.

use shell_energy::ShellEnergy;

use super::GeodesicError;
use super::exp2::{Exp2Options, Exp2Report, Exp2Solver};

/// A shot path and the report of every `Exp2` step.
#[derive(Debug, Clone)]
pub struct ShootPath {
    /// `y_0, y_1, …`: the two given shapes, then one per step.
    pub frames: Vec<Vec<f64>>,
    /// Report of step `k` (which produced `frames[k + 2]`).
    pub steps: Vec<Exp2Report>,
}

impl ShootPath {
    /// The last frame.
    pub fn end(&self) -> &[f64] {
        self.frames.last().map_or(&[], Vec::as_slice)
    }
}

/// Extrapolates the motion `y0 → y1` by `steps` `Exp2` steps;
/// `progress(k, report)` is called after step `k` (1-based).
///
/// Errors: [`GeodesicError::Exp2NotConverged`] names the failing step and
/// carries the frames computed before it.
pub fn shoot(
    energy: &ShellEnergy,
    y0: &[f64],
    y1: &[f64],
    steps: usize,
    options: &Exp2Options,
    mut progress: impl FnMut(usize, &Exp2Report),
) -> Result<ShootPath, GeodesicError> {
    let mut solver = Exp2Solver::new(energy, *options)?;
    let mut path = ShootPath {
        frames: vec![y0.to_vec(), y1.to_vec()],
        steps: Vec::with_capacity(steps),
    };
    for k in 1..=steps {
        let n = path.frames.len();
        match solver.step(&path.frames[n - 2], &path.frames[n - 1]) {
            Ok((z, report)) => {
                progress(k, &report);
                path.frames.push(z);
                path.steps.push(report);
            }
            Err(GeodesicError::Exp2NotConverged { report, .. }) => {
                return Err(GeodesicError::Exp2NotConverged {
                    step: k,
                    report,
                    frames: path.frames,
                });
            }
            Err(e) => return Err(e),
        }
    }
    Ok(path)
}

/// `EXP^K_y(v)`: the path `y_0 … y_K` shot from `y` with velocity `v`
/// (`y_1 = y + v/K`); its end is [`ShootPath::end`].
pub fn discrete_exp(
    energy: &ShellEnergy,
    y: &[f64],
    v: &[f64],
    segments: usize,
    options: &Exp2Options,
    progress: impl FnMut(usize, &Exp2Report),
) -> Result<ShootPath, GeodesicError> {
    if segments == 0 {
        return Err(GeodesicError::NoSegments);
    }
    if v.len() != y.len() {
        return Err(GeodesicError::Energy(
            shell_energy::EnergyError::WrongLength {
                which: "velocity",
                len: v.len(),
                vertices: y.len() / 3,
            },
        ));
    }
    let k = segments as f64;
    let y1: Vec<f64> = y.iter().zip(v).map(|(a, b)| a + b / k).collect();
    shoot(energy, y, &y1, segments - 1, options, progress)
}
