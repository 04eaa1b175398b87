//! The viewer's CPU side on the bundled demo models: scrubbed shapes are
//! the stored frames (exactly at a stored value, linearly between), linear
//! paths are `X̂ + t σ W`, and the colour fields add up to the energy.

use shellpca_viewer::colour::{Field, FieldBuffers};
use shellpca_viewer::open::demo_models;
use shellpca_viewer::scene::{LoadedModel, PathKind};

fn shell() -> LoadedModel {
    demo_models().unwrap().remove(0)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn shot_shapes_are_the_stored_frames_and_interpolate_between_them() {
    let m = shell();
    assert_eq!(m.model.kind, shell_pca::model::ModelKind::Shell);
    let paths = m.model.mode_paths.as_ref().unwrap();
    let shot = paths.shot.as_ref().unwrap();
    let size = m.model.mean.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut shape = Vec::new();
    // Zero coefficients: the mean.
    let status = m.shape_into(&[0.0; 3], PathKind::Shot, &mut shape);
    assert_eq!(shape, m.model.mean);
    assert_eq!(status, Default::default());
    for (j, &t) in paths.sigma_values.iter().enumerate() {
        m.shape_into(&[t], PathKind::Shot, &mut shape);
        assert!(max_diff(&shape, &shot[0][j]) <= 1e-12 * size, "frame {j}");
    }
    // Half-way between two stored frames: their average.
    let (a, b) = (paths.sigma_values[5], paths.sigma_values[6]);
    let status = m.shape_into(&[0.5 * (a + b)], PathKind::Shot, &mut shape);
    let mid: Vec<f64> = shot[0][5]
        .iter()
        .zip(&shot[0][6])
        .map(|(x, y)| 0.5 * (x + y))
        .collect();
    assert!(max_diff(&shape, &mid) <= 1e-12 * size);
    assert!(!status.clamped && !status.linear_fallback && !status.unreached);
    // Beyond the stored range: held at the end frame, and said so.
    let last = *paths.sigma_values.last().unwrap();
    let status = m.shape_into(&[last + 1.0], PathKind::Shot, &mut shape);
    assert!(status.clamped);
    assert!(max_diff(&shape, shot[0].last().unwrap()) <= 1e-12 * size);
    // A mode without a stored path is shown linearly, and said so.
    let k = paths.linear.len();
    assert!(
        k < m.mode_count(),
        "the demo stores paths of the first modes only"
    );
    let mut t = vec![0.0; k + 1];
    t[k] = 1.0;
    let status = m.shape_into(&t, PathKind::Shot, &mut shape);
    assert!(status.linear_fallback);
}

#[test]
fn linear_shapes_are_mean_plus_scaled_modes() {
    let m = shell();
    let mut shape = Vec::new();
    m.shape_into(&[1.5, -0.5], PathKind::Linear, &mut shape);
    let s = m.sigmas.clone();
    for (i, x) in shape.iter().enumerate() {
        let want =
            m.model.mean[i] + 1.5 * s[0] * m.model.modes[0][i] - 0.5 * s[1] * m.model.modes[1][i];
        assert!((x - want).abs() <= 1e-12 * (1.0 + want.abs()));
    }
    // The stored linear frames agree with the formula.
    let paths = m.model.mode_paths.as_ref().unwrap();
    let j = paths.sigma_values.len() - 1;
    m.shape_into(&[paths.sigma_values[j]], PathKind::Linear, &mut shape);
    assert!(max_diff(&shape, &paths.linear[0][j]) < 1e-10);
}

#[test]
fn colour_fields_add_up_to_the_energy_and_ignore_rigid_motions() {
    let m = shell();
    let mut shape = Vec::new();
    m.shape_into(&[2.0], PathKind::Shot, &mut shape);
    let parts = m.energy.energy(&m.model.mean, &shape).unwrap();
    let mut f = FieldBuffers::default();
    f.evaluate(&m, &shape, Field::Membrane).unwrap();
    let mem: f64 = f.values.iter().zip(&m.face_areas).map(|(v, a)| v * a).sum();
    assert!(
        (mem - parts.membrane).abs() <= 1e-10 * parts.membrane,
        "{mem} vs {}",
        parts.membrane
    );
    f.evaluate(&m, &shape, Field::Bending).unwrap();
    let bend: f64 = f.values.iter().zip(&m.face_areas).map(|(v, a)| v * a).sum();
    assert!(
        (bend - parts.bending).abs() <= 1e-10 * parts.bending,
        "{bend} vs {}",
        parts.bending
    );
    assert!(parts.membrane > 0.0 && parts.bending > 0.0);
    // Displacement after alignment: a rigidly moved shape gives the same field.
    f.evaluate(&m, &shape, Field::Displacement).unwrap();
    let before = f.values.clone();
    assert!(f.max() > 0.0);
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 0.7);
    let moved: Vec<f64> = shape
        .chunks_exact(3)
        .flat_map(|p| {
            let q = r * nalgebra::Vector3::new(p[0], p[1], p[2])
                + nalgebra::Vector3::new(2.0, -1.0, 0.5);
            [q.x, q.y, q.z]
        })
        .collect();
    f.evaluate(&m, &moved, Field::Displacement).unwrap();
    assert!(max_diff(&before, &f.values) < 1e-9 * f.max());
    f.evaluate(&m, &shape, Field::None).unwrap();
    assert!(f.values.is_empty());
}
