//! Issue 2: reference values from an independent implementation (GOAST,
//! paper-scaled, μ = λ = 1) on `goast-cactus/cactus0.ply → cactus1.ply`.

mod common;

use shell_energy::{ShellEnergy, ShellParams};
use shell_pca::io::{LoadOptions, load_mesh_set};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn issue_2_goast_reference_values_on_cactus() {
    let Some(dir) = common::data_dir("issue_2_goast_reference_values_on_cactus") else {
        return;
    };
    let set = load_mesh_set(
        &[
            dir.join("goast-cactus/cactus0.ply"),
            dir.join("goast-cactus/cactus1.ply"),
        ],
        &LoadOptions::default(),
    )
    .unwrap();
    let (a, b) = (&set.shapes[0], &set.shapes[1]);

    // Energies, coordinates parsed as f64 (as our reader does).
    let e = ShellEnergy::new(set.topology.clone(), ShellParams::with_bending_weight(1e-3));
    let w = e.energy(a, b).unwrap();
    assert!(
        rel(w.membrane, 0.0328095103238) < 1e-6,
        "membrane {}",
        w.membrane
    );
    assert!(
        rel(w.bending, 1.98802842903) < 1e-6,
        "bending {}",
        w.bending
    );

    // Coordinates rounded to f32, as GOAST parsed them.
    let f32ify = |x: &[f64]| x.iter().map(|&v| v as f32 as f64).collect::<Vec<_>>();
    let (a32, b32) = (f32ify(a), f32ify(b));
    let w32 = e.energy(&a32, &b32).unwrap();
    assert!(
        rel(w32.membrane, 0.0328095151934) < 1e-6,
        "membrane f32 {}",
        w32.membrane
    );
    assert!(
        rel(w32.bending, 1.98804607662) < 1e-6,
        "bending f32 {}",
        w32.bending
    );

    // The gradient norms were computed with GOAST's bending weight 1e-3 in
    // its own scaling, which lacks the factor 3 of D̄_e: γ = 1e-3/3 in ours.
    // (With γ = 1e-3 in our scaling they would be 1.315 and 1.572.)
    let e = ShellEnergy::new(
        set.topology.clone(),
        ShellParams::with_bending_weight(1e-3 / 3.0),
    );
    let mut g = vec![0.0; a.len()];
    e.gradient_deformed(&a32, &b32, &mut g).unwrap();
    assert!(
        rel(common::norm(&g), 0.485148301) < 1e-6,
        "|∂₂W| {}",
        common::norm(&g)
    );
    e.gradient_reference(&a32, &b32, &mut g).unwrap();
    assert!(
        rel(common::norm(&g), 0.584278129) < 1e-6,
        "|∂₁W| {}",
        common::norm(&g)
    );
}
