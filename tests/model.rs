//! Shape models (issue 5): Euclidean and Shell PCA on the demo tubes.

mod common;

use nalgebra::DMatrix;
use shell_energy::ShellParams;
use shell_pca::geodesic::{GeodesicOptions, discrete_exp, discrete_log};
use shell_pca::model::file::{ModelFileError, load_model, save_model};
use shell_pca::model::synth::{ModePathOptions, ModePaths, Synthesis, Units};
use shell_pca::model::{
    BuildOptions, ModelError, ModelKind, ShapeModel, TangentOptions, Tangents, build_model,
    procrustes_mean,
};

use common::norm;

fn tubes(count: usize) -> (Vec<Vec<f64>>, Vec<[usize; 3]>) {
    let (shapes, faces, _) = shell_pca::synthetic::demo_tubes(count);
    (shapes, faces)
}

fn build(kind: ModelKind, shapes: &[Vec<f64>], faces: &[[usize; 3]]) -> ShapeModel {
    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let options = BuildOptions::new(kind, ShellParams::for_shape(&shapes[0]));
    build_model(&refs, faces, &options, |_| {}).unwrap()
}

#[test]
fn euclidean_pca_equals_the_svd_of_the_centred_aligned_data() {
    let (shapes, faces) = tubes(6);
    let model = build(ModelKind::Euclidean, &shapes, &faces);
    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let (mean, aligned) = procrustes_mean(&refs, 50);
    assert!(shell_pca::align::rms_distance(&mean, &model.mean) < 1e-12);
    let d = mean.len();
    let data = DMatrix::from_fn(d, 6, |r, c| aligned[c][r] - mean[r]);
    let svd = data.svd(true, false);
    let u = svd.u.unwrap();
    let mut sv: Vec<(f64, usize)> = svd
        .singular_values
        .iter()
        .copied()
        .enumerate()
        .map(|(i, s)| (s, i))
        .collect();
    sv.sort_by(|a, b| b.0.total_cmp(&a.0));
    // Centred data of 6 shapes has rank 5: one eigenvalue dropped.
    assert_eq!(model.mode_count(), 5);
    assert_eq!(model.dropped, 1);
    for (k, &(s, i)) in sv.iter().take(5).enumerate() {
        let l = model.eigenvalues[k];
        assert!(
            (l - s * s).abs() <= 1e-9 * sv[0].0 * sv[0].0,
            "mode {k}: {l} vs {}",
            s * s
        );
        // Same direction (up to sign): |<W_k/|W_k|, u_i>| = 1.
        let w = &model.modes[k];
        let c: f64 = w
            .iter()
            .zip(u.column(i).iter())
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / norm(w);
        assert!((c.abs() - 1.0).abs() < 1e-8, "mode {k}: cosine {c}");
    }
}

fn check_model_identities(model: &ShapeModel, shapes: &[Vec<f64>]) {
    let energy = model.energy().unwrap();
    let metric = model.metric(&energy).unwrap();
    let k = model.mode_count();
    // Orthonormal in the model's metric.
    for a in 0..k {
        for b in 0..k {
            let g = metric.inner(&model.modes[a], &model.modes[b]);
            let expect = if a == b { 1.0 } else { 0.0 };
            assert!((g - expect).abs() < 1e-8, "g(W{a}, W{b}) = {g}");
        }
    }
    // Sign convention: the training shape with the largest |c_ik| has
    // c_ik > 0 (models built twice point their modes the same way).
    for j in 0..k {
        let big = model
            .coefficients
            .iter()
            .map(|c| c[j])
            .fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
        assert!(big > 0.0, "mode {j}: largest training coefficient {big}");
    }
    // Cov W_k = (1/m) Σ_i U_i g(U_i, W_k) = λ_k/m W_k.
    let m = shapes.len() as f64;
    let displacements: Vec<Vec<f64>> = shapes
        .iter()
        .map(|s| {
            shell_pca::align::align_to(s, &model.mean)
                .iter()
                .zip(&model.mean)
                .map(|(a, b)| a - b)
                .collect()
        })
        .collect();
    for (kk, w) in model.modes.iter().enumerate() {
        let mut cov = vec![0.0; w.len()];
        for u in &displacements {
            let g = metric.inner(u, w);
            for (c, x) in cov.iter_mut().zip(u) {
                *c += g * x / m;
            }
        }
        let expect: Vec<f64> = w.iter().map(|x| model.variances()[kk] * x).collect();
        let err: Vec<f64> = cov.iter().zip(&expect).map(|(a, b)| a - b).collect();
        // Round-off relative to the operator's size (λ_max/m), not to this
        // mode's (possibly much smaller) variance.
        let scale = model.variances()[0] * norm(w);
        assert!(
            norm(&err) <= 1e-9 * scale,
            "mode {kk}: Cov W != λ/m W: {:e}",
            norm(&err) / norm(&expect)
        );
    }
    // Compactness: monotone, ends at 1.
    let c = model.compactness();
    assert!(c.windows(2).all(|w| w[1] >= w[0]));
    assert!((c[k - 1] - 1.0).abs() < 1e-12);
    // A training shape projected with all modes comes back (linear).
    for (i, s) in shapes.iter().enumerate() {
        let p = model.project(&energy, &metric, s, k).unwrap();
        let rec = model
            .shape_of(&energy, &p.tangent, &Synthesis::Linear)
            .unwrap();
        let d = shell_pca::align::rms_distance(&rec, &p.aligned);
        assert!(d < 1e-8, "shape {i} reconstructed with rms error {d:e}");
        for (a, b) in p.coefficients.iter().zip(&model.coefficients[i]) {
            assert!((a - b).abs() < 1e-8 * (1.0 + b.abs()));
        }
    }
    // Zero coefficients give the mean, linear and shot.
    let zero = vec![0.0; k];
    for syn in [
        Synthesis::Linear,
        Synthesis::Shot {
            steps: 3,
            exp2: Default::default(),
        },
    ] {
        let x = model
            .synthesize(&energy, &zero, Units::Sigma, &syn)
            .unwrap();
        assert!(shell_pca::align::rms_distance(&x, &model.mean) < 1e-12);
    }
}

#[test]
fn euclidean_model_identities() {
    let (shapes, faces) = tubes(6);
    let model = build(ModelKind::Euclidean, &shapes, &faces);
    check_model_identities(&model, &shapes);
}

#[test]
fn shell_model_identities_and_a_mean_with_less_energy() {
    let (shapes, faces) = tubes(6);
    let model = build(ModelKind::Shell, &shapes, &faces);
    assert!(model.mean_report.as_ref().unwrap().converged());
    check_model_identities(&model, &shapes);
    let euclid = build(ModelKind::Euclidean, &shapes, &faces);
    let energy = model.energy().unwrap();
    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let shell_sum = energy.energy_sum(&refs, None, &model.mean).unwrap().total;
    let euclid_sum = energy.energy_sum(&refs, None, &euclid.mean).unwrap().total;
    assert!(shell_sum < euclid_sum);
}

#[test]
fn shot_mode_paths_agree_with_linear_ones_to_first_order_and_bend_on_articulated_data() {
    let (shapes, faces) = tubes(6);
    let mut model = build(ModelKind::Shell, &shapes, &faces);
    let energy = model.energy().unwrap();
    let sigma = model.sigmas()[0];
    let size = shell_energy::geometry::bounding_box_diagonal(&model.mean);
    // Small σ: the shot and linear frames differ by O(t²).
    let mut gaps = Vec::new();
    for t in [0.05, 0.025] {
        let options = ModePathOptions {
            modes: 1,
            max_sigma: t,
            frames_per_side: 2,
            ..Default::default()
        };
        let p = model
            .compute_mode_paths(&energy, &options, |_, _| {})
            .unwrap();
        let shot = &p.shot.as_ref().unwrap()[0][4];
        let linear = &p.linear[0][4];
        let step = shell_pca::align::rms_distance(linear, &model.mean);
        assert!(
            (step - t * sigma * norm(&model.modes[0]) / (model.mean.len() as f64 / 3.0).sqrt())
                .abs()
                < 1e-9 * size
        );
        gaps.push(shell_pca::align::aligned_rms_distance(shot, linear) / step);
    }
    assert!(gaps[0] < 0.05, "{gaps:?}");
    assert!(
        gaps[1] < 0.6 * gaps[0],
        "relative gap must shrink with t: {gaps:?}"
    );
    // At 2σ on the bent tubes the paths differ measurably.
    let options = ModePathOptions {
        modes: 2,
        max_sigma: 2.0,
        frames_per_side: 4,
        ..Default::default()
    };
    let p = model
        .compute_mode_paths(&energy, &options, |_, _| {})
        .unwrap();
    let ok = p.shot_converged.as_ref().unwrap();
    assert!(ok.iter().flatten().all(|&b| b), "{ok:?}");
    let shot = &p.shot.as_ref().unwrap()[0][8];
    let gap = shell_pca::align::aligned_rms_distance(shot, &p.linear[0][8]);
    assert!(gap > 1e-3 * size, "gap {gap:e} vs size {size}");
    // The shot path keeps the tube's area better than the linear one: its
    // worst area change over the two ends (±2σ) is smaller. (Not at each
    // end: on one side both change little and the linear one less.)
    let area = |x: &[f64]| -> f64 {
        shell_energy::geometry::face_areas(energy.topology(), x)
            .iter()
            .sum()
    };
    let a0 = area(&model.mean);
    let worst = |frames: &[Vec<f64>]| {
        [0, 8]
            .map(|j| (area(&frames[j]) / a0 - 1.0).abs())
            .into_iter()
            .fold(0.0, f64::max)
    };
    let (da_shot, da_linear) = (worst(&p.shot.as_ref().unwrap()[0]), worst(&p.linear[0]));
    assert!(da_shot < da_linear, "{da_shot} vs {da_linear}");
    model.mode_paths = Some(p);

    // Round trip through the model file, bit-exact.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.npz");
    save_model(&model, &path).unwrap();
    let back = load_model(&path).unwrap();
    assert_eq!(back.kind, model.kind);
    assert_eq!(back.mean, model.mean);
    assert_eq!(back.faces, model.faces);
    assert_eq!(back.modes, model.modes);
    assert_eq!(back.eigenvalues, model.eigenvalues);
    assert_eq!(back.coefficients, model.coefficients);
    assert_eq!(back.params, model.params);
    assert_eq!(back.mode_paths, model.mode_paths);
}

#[test]
fn damaged_model_files_are_refused_with_a_clear_error() {
    let (shapes, faces) = tubes(4);
    let model = build(ModelKind::Euclidean, &shapes, &faces);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.npz");
    save_model(&model, &path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // Truncated.
    let cut = dir.path().join("cut.npz");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(matches!(
        load_model(&cut),
        Err(ModelFileError::NotNpz { .. })
    ));
    // Rewrite with one array removed / replaced, via the zip crate's reader
    // and our writer's own format: easiest is to patch the model.
    let mut other = model.clone();
    other.modes.pop();
    other.eigenvalues.pop();
    // Coefficients still have k columns: a shape mismatch on load.
    let bad = dir.path().join("bad.npz");
    save_model(&other, &bad).unwrap();
    match load_model(&bad) {
        Err(ModelFileError::BadArray { name, reason, .. }) => {
            assert!(
                name == "coefficients" || name == "variances",
                "{name}: {reason}"
            );
        }
        other => panic!("expected a shape error, got {other:?}"),
    }
    // Unknown version: patch the version bytes (the array's data is the 8
    // bytes after its header, a little-endian 1).
    let mut patched = bytes.clone();
    let needle = b"format_version.npy";
    let at = patched
        .windows(needle.len())
        .position(|w| w == needle)
        .unwrap();
    let magic = patched[at..]
        .windows(6)
        .position(|w| w == b"\x93NUMPY")
        .unwrap()
        + at;
    let hlen = u16::from_le_bytes([patched[magic + 8], patched[magic + 9]]) as usize;
    let data = magic + 10 + hlen;
    patched[data..data + 8].copy_from_slice(&7i64.to_le_bytes());
    let v7 = dir.path().join("v7.npz");
    std::fs::write(&v7, &patched).unwrap();
    match load_model(&v7) {
        // The zip CRC catches the edit first, or the version check does.
        Err(ModelFileError::UnsupportedVersion { found: 7, .. })
        | Err(ModelFileError::NotNpz { .. }) => {}
        other => panic!("expected a version error, got {other:?}"),
    }
    let msg = load_model(&cut).unwrap_err().to_string();
    assert!(msg.contains("cut.npz"), "{msg}");
}

#[test]
fn shot_frames_with_several_steps_per_frame_are_the_finer_exp_of_the_same_velocity() {
    let (shapes, faces) = tubes(6);
    let model = build(ModelKind::Shell, &shapes, &faces);
    let energy = model.energy().unwrap();
    let size = shell_energy::geometry::bounding_box_diagonal(&model.mean);
    let (f, s, max_sigma) = (2, 3, 1.0);
    let options = ModePathOptions {
        modes: 1,
        max_sigma,
        frames_per_side: f,
        steps_per_frame: s,
        ..Default::default()
    };
    let p = model
        .compute_mode_paths(&energy, &options, |_, _| {})
        .unwrap();
    assert!(p.shot_converged.as_ref().unwrap()[0].iter().all(|&b| b));
    let sigma = model.sigmas()[0];
    for (j, sign) in [(1, 1.0), (2, 1.0), (2, -1.0)] {
        // Frame j is EXP^{jS} of j/F of the velocity, not EXP^j.
        let t = sign * max_sigma * j as f64 / f as f64;
        let v: Vec<f64> = model.modes[0].iter().map(|w| t * sigma * w).collect();
        let fine = shell_pca::geodesic::discrete_exp(
            &energy,
            &model.mean,
            &v,
            j * s,
            &Default::default(),
            |_, _| {},
        )
        .unwrap();
        let idx = if sign > 0.0 { f + j } else { f - j };
        let frame = &p.shot.as_ref().unwrap()[0][idx];
        let gap = shell_pca::align::rms_distance(frame, fine.frames.last().unwrap());
        assert!(gap < 1e-7 * size, "frame {idx}: {gap:e}");
        let coarse = shell_pca::geodesic::discrete_exp(
            &energy,
            &model.mean,
            &v,
            j,
            &Default::default(),
            |_, _| {},
        )
        .unwrap();
        let coarse_gap = shell_pca::align::rms_distance(frame, coarse.frames.last().unwrap());
        assert!(
            coarse_gap > 1e3 * gap.max(1e-12 * size),
            "frame {idx}: {coarse_gap:e}"
        );
    }
}

/// The largest first-order shrinking rate `−(d|T|/dt)/|T|` over the faces
/// when the mean moves along `σ_1 W_1` (per σ).
fn mode_1_shrink_rate(model: &ShapeModel) -> f64 {
    let topo = model.topology().unwrap();
    let sigma = model.sigmas()[0];
    let h = 1e-6;
    let moved = |t: f64| -> Vec<f64> {
        let x: Vec<f64> = model
            .mean
            .iter()
            .zip(&model.modes[0])
            .map(|(x, w)| x + t * sigma * w)
            .collect();
        shell_energy::geometry::face_areas(&topo, &x)
    };
    let (plus, minus, at) = (moved(h), moved(-h), moved(0.0));
    (0..at.len())
        .map(|f| -(plus[f] - minus[f]) / (2.0 * h) / at[f])
        .fold(f64::MIN, f64::max)
}

/// Issue 7: a model built from logarithms (`U_i = LOG^K_X̂(X_i)`): every
/// training shape is the end of the shot path of its own coefficients,
/// projecting it computes the same coefficients, and the file keeps the
/// tangents.
#[test]
fn issue_7_logarithm_tangents_shoot_back_to_every_training_shape() {
    let (shapes, faces) = tubes(5);
    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let params = ShellParams::for_shape(&shapes[0]);
    let geodesic = GeodesicOptions {
        segments: 4,
        ..GeodesicOptions::default()
    };
    let mut options = BuildOptions::new(ModelKind::Shell, params);
    options.tangents = TangentOptions::Logarithms(geodesic.clone());
    let (mut logs, mut done) = (0, Vec::new());
    let model = build_model(&refs, &faces, &options, |p| match p {
        shell_pca::model::BuildProgress::Logarithm { .. } => logs += 1,
        shell_pca::model::BuildProgress::LogarithmDone { shape, .. } => done.push(shape),
        shell_pca::model::BuildProgress::Mean(_) => {}
    })
    .unwrap();
    assert_eq!(
        model.tangents,
        Tangents::Logarithms(shell_pca::model::LogarithmSettings::of(&geodesic))
    );
    assert!(logs > 0);
    assert_eq!(done, vec![0, 1, 2, 3, 4]);
    let displaced = build(ModelKind::Shell, &shapes, &faces);
    assert_eq!(displaced.tangents, Tangents::Displacements);
    assert_eq!(
        model.mean, displaced.mean,
        "the mean does not depend on the tangents"
    );

    let energy = model.energy().unwrap();
    let metric = model.metric(&energy).unwrap();
    let size = shell_energy::geometry::bounding_box_diagonal(&model.mean);
    let k = model.mode_count();
    assert_eq!(k, 5);
    for (i, s) in refs.iter().enumerate() {
        // The training coefficients are those of the logarithm …
        let aligned = shell_pca::align::align_to(s, &model.mean);
        let (log, _) = discrete_log(&energy, &model.mean, &aligned, &geodesic, |_, _| {}).unwrap();
        let v = model.tangent(&model.coefficients[i], Units::Raw).unwrap();
        let err: Vec<f64> = v.iter().zip(&log).map(|(a, b)| a - b).collect();
        assert!(
            norm(&err) <= 1e-8 * norm(&log),
            "shape {i}: sum c W differs from LOG by {:e}",
            norm(&err) / norm(&log)
        );
        // … and projecting the shape computes it again.
        let p = model.project(&energy, &metric, s, k).unwrap();
        for (a, b) in p.coefficients.iter().zip(&model.coefficients[i]) {
            assert!(
                (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
                "shape {i}: {a} vs {b}"
            );
        }
        // EXP^K of it returns the training shape.
        let end = discrete_exp(&energy, &model.mean, &v, 4, &Default::default(), |_, _| {})
            .unwrap()
            .end()
            .to_vec();
        let d =
            shell_pca::align::rms_distance(&shell_pca::align::align_to(&end, &aligned), &aligned);
        assert!(
            d <= 1e-5 * size,
            "shape {i}: EXP(LOG) is {:e} of the size away",
            d / size
        );
    }

    // The file keeps the tangents, with settings other than the defaults …
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.npz");
    save_model(&model, &path).unwrap();
    assert_eq!(load_model(&path).unwrap().tangents, model.tangents);
    let custom = shell_pca::model::LogarithmSettings {
        init: shell_pca::geodesic::GeodesicInit::LinearBlend,
        average_tolerance: 1e-2,
        relative_tolerance: 1e-9,
        absolute_tolerance: 1e-11,
        levels: 2,
        coarsest_fraction: 0.5,
        ..shell_pca::model::LogarithmSettings::with_segments(3)
    };
    assert_eq!(
        shell_pca::model::LogarithmSettings::of(&custom.geodesic_options()),
        custom
    );
    let mut recorded = model.clone();
    recorded.tangents = Tangents::Logarithms(custom);
    save_model(&recorded, &path).unwrap();
    let recorded = load_model(&path).unwrap();
    assert_eq!(recorded.tangents, Tangents::Logarithms(custom));
    // … and a projected shape's logarithm is solved with them.
    let aligned = shell_pca::align::align_to(refs[1], &model.mean);
    let (_, u) = recorded.tangent_of(&energy, refs[1]).unwrap();
    let with = |options: &GeodesicOptions| {
        discrete_log(&energy, &model.mean, &aligned, options, |_, _| {})
            .unwrap()
            .0
    };
    assert_eq!(u, with(&custom.geodesic_options()));
    assert_ne!(
        u,
        with(&GeodesicOptions {
            segments: 3,
            ..GeodesicOptions::default()
        })
    );

    // A Euclidean model has no geodesics.
    let mut euclidean = BuildOptions::new(ModelKind::Euclidean, params);
    euclidean.tangents = TangentOptions::Logarithms(geodesic);
    assert!(matches!(
        build_model(&refs, &faces, &euclidean, |_| {}),
        Err(ModelError::LogarithmsNeedShell)
    ));
}

/// Issue 7: on articulated data the displacement `X_i − X̂` of a rotated
/// limb is its chord, which shrinks the limb's faces to first order; the
/// modes inherit it, and a shot mode keeps shrinking them (straight in
/// `√|T|`) until they collapse at a finite multiple of σ (FAUST 5: an arm
/// at ≈ 1σ). Logarithms are initial velocities of the paths that reach the
/// inputs: on the first horse frames mode 1 shrinks no face nearly as fast.
#[test]
fn issue_7_logarithm_modes_of_the_horse_do_not_shrink_its_legs() {
    let Some(dir) = common::data_dir("issue_7_logarithm_modes_of_the_horse") else {
        return;
    };
    let files: Vec<_> = (1..=HORSE_FRAMES)
        .map(|k| dir.join(format!("sumner-horse-gallop/{k:04}.obj")))
        .collect();
    let set = common::load_repaired(&files);
    let refs = set.shape_slices();
    let mut options = BuildOptions::new(ModelKind::Shell, ShellParams::for_shape(refs[0]));
    let displaced = build_model(&refs, &set.faces, &options, |_| {}).unwrap();
    options.tangents = TangentOptions::Logarithms(GeodesicOptions {
        segments: 4,
        ..GeodesicOptions::default()
    });
    options.mean.init = shell_pca::mean::MeanInit::Given(displaced.mean.clone());
    let logarithms = build_model(&refs, &set.faces, &options, |_| {}).unwrap();
    let (log_rate, disp_rate) = (
        mode_1_shrink_rate(&logarithms),
        mode_1_shrink_rate(&displaced),
    );
    eprintln!(
        "mode 1 shrink rate per sigma: logarithms {log_rate:.3}, displacements {disp_rate:.3}"
    );
    assert!(disp_rate > 1.0, "displacements: {disp_rate}");
    assert!(log_rate < 0.75 * disp_rate, "{log_rate} vs {disp_rate}");
}

const HORSE_FRAMES: usize = 10;

/// Issue 7: a shot path that stops names the face that was collapsing in
/// the last frame it reached, on the side where it stopped.
#[test]
fn issue_7_a_stopped_shot_path_names_its_collapsing_face() {
    let (mean, faces) = shell_pca::synthetic::grid(5, 5, 1.0, 1.0);
    let topology = shell_energy::Topology::new(mean.len() / 3, &faces).unwrap();
    // Frame +½σ: vertex `a` of face 12 moved 95 % of the way to the
    // midpoint of the face's other edge, so face 12 keeps 5 % of its area.
    let [a, b, c] = faces[12];
    let mut squeezed = mean.clone();
    for d in 0..3 {
        let mid = 0.5 * (mean[3 * b + d] + mean[3 * c + d]);
        squeezed[3 * a + d] = mean[3 * a + d] + 0.95 * (mid - mean[3 * a + d]);
    }
    let frames = vec![
        mean.clone(),
        mean.clone(),
        mean.clone(),
        squeezed.clone(),
        squeezed.clone(),
    ];
    let paths = ModePaths {
        sigma_values: vec![-1.0, -0.5, 0.0, 0.5, 1.0],
        linear: vec![frames.clone(); 2],
        shot: Some(vec![frames; 2]),
        // Mode 1 stops after +½σ; mode 2 reaches −½σ only.
        shot_converged: Some(vec![
            vec![true, true, true, true, false],
            vec![false, true, true, false, false],
        ]),
    };
    let stops = paths.shot_stops(&topology, &mean);
    assert_eq!(stops.len(), 2);
    assert!(stops[0][0].is_none(), "mode 1 reached every negative frame");
    let plus = stops[0][1].expect("mode 1 stopped on the positive side");
    assert_eq!(plus.reached_sigma, 0.5);
    // Face 12 keeps 5 %; on the grid a neighbour of `a` may go further.
    let (face, ratio) = plus.smallest_face.expect("a frame was reached");
    assert!(faces[face].contains(&a), "face {face}");
    assert!(ratio <= 0.05 + 1e-9, "{ratio}");
    let areas = |x: &[f64]| shell_energy::geometry::face_areas(&topology, x);
    let (a0, a1) = (areas(&mean), areas(&squeezed));
    assert!((ratio - a1[face] / a0[face]).abs() < 1e-12);
    let minus = stops[1][0].expect("mode 2 stopped on the negative side");
    assert_eq!(minus.reached_sigma, -0.5);
    let (_, unchanged) = minus.smallest_face.expect("a frame was reached");
    assert!((unchanged - 1.0).abs() < 1e-12);
    // Not even +½σ reached: the stop is at the mean, with no face to name.
    let at_mean = stops[1][1].expect("mode 2 stopped on the positive side");
    assert_eq!(at_mean.reached_sigma, 0.0);
    assert_eq!(at_mean.smallest_face, None);
}

/// Issue 7 at the paper's resolution: the face poses simplified together to
/// 3000 vertices (the held-out `9.obj` following the collapses), a Shell
/// model from discrete logarithms, and the held-out face reconstructed with
/// all 8 modes by shooting (`EXP`, 8 steps). With displacements that shot
/// fails at step 5 of 8 (a face collapses); from logarithms it converges and
/// lands nearer the held-out face than the mean it starts from.
#[test]
fn issue_7_held_out_face_is_shot_from_logarithms_at_3000_vertices() {
    let Some(dir) = common::data_dir("issue_7_held_out_face_is_shot_from_logarithms") else {
        return;
    };
    let faces_dir = dir.join("sumner-face-poses");
    let mut files = vec![faces_dir.join("face-poses.obj")];
    files.extend((1..=9).map(|k| faces_dir.join(format!("{k}.obj"))));
    let fine = shell_pca::io::load_mesh_set(&files, &Default::default()).unwrap();
    let slices = fine.shape_slices();
    let coarse = shell_pca::multires::simplify_groupwise(
        &fine.faces,
        &slices[..9],
        &shell_pca::multires::SimplifyOptions::to_vertices(3000),
    )
    .unwrap();
    assert_eq!(coarse.kept.len(), 3000);
    let topology = shell_energy::Topology::new(3000, &coarse.faces).unwrap();
    let mut shapes: Vec<Vec<f64>> = fine.shapes.iter().map(|x| coarse.restrict(x)).collect();
    let mut held = shapes.pop().unwrap();
    let defects = shell_pca::defects::DefectOptions::default();
    let rounds = shell_pca::defects::DEFAULT_REPAIR_ROUNDS;
    shell_pca::defects::repair_defects(&topology, &mut shapes, &defects, rounds);

    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let mut options = BuildOptions::new(ModelKind::Shell, ShellParams::for_shape(refs[0]));
    options.tangents = TangentOptions::Logarithms(GeodesicOptions {
        segments: 4,
        ..GeodesicOptions::default()
    });
    let model = build_model(&refs, &coarse.faces, &options, |_| {}).unwrap();
    shell_pca::defects::repair_relative_to(&topology, &[&model.mean], &mut held, &defects, rounds);
    let energy = model.energy().unwrap();
    let metric = model.metric(&energy).unwrap();
    let p = model.project(&energy, &metric, &held, 8).unwrap();
    let synthesis = Synthesis::Shot {
        steps: 8,
        exp2: Default::default(),
    };
    let shot = model.shape_of(&energy, &p.tangent, &synthesis).unwrap();
    let from_mean = shell_pca::model::eval::mean_vertex_distance(&model.mean, &p.aligned);
    let from_shot = shell_pca::model::eval::mean_vertex_distance(&shot, &p.aligned);
    eprintln!("mean vertex distance to 9.obj: mean {from_mean:.4}, shot K = 8 {from_shot:.4}");
    // Measured: 0.224 and 0.108 (diagonal 2.71).
    assert!(from_shot < 0.7 * from_mean, "{from_shot} vs {from_mean}");
}
