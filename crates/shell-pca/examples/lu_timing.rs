//! Times the sparse LU and Cholesky factorisations on a real mesh pattern.
use shell_energy::{ShellEnergy, ShellParams};
use shell_pca::io::{LoadOptions, load_mesh_set};
use shell_pca::newton::{PinnedLu, ShiftedCholesky};
use std::time::Instant;
fn main() {
    let root = shell_pca::data::shared_data_dir("../shared/data").unwrap();
    for (dir, a, b) in [
        ("goast-cactus", "cactus0.ply", "cactus1.ply"),
        ("goast-finger", "finger0.ply", "finger1.ply"),
    ] {
        let set = load_mesh_set(
            &[root.join(dir).join(a), root.join(dir).join(b)],
            &LoadOptions::default(),
        )
        .unwrap();
        let s = set.shape_slices();
        let e = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(s[0]));
        let mut m = e.pattern().zeros();
        let t = Instant::now();
        e.hessian_mixed(s[0], s[1], &mut m).unwrap();
        let th = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut lu = PinnedLu::new(e.pattern().symbolic()).unwrap();
        let ts = t.elapsed().as_secs_f64();
        lu.set_pinned(&[0, 1, 2, 4, 5, 8]);
        let t = Instant::now();
        for _ in 0..3 {
            lu.factorize(&m).unwrap();
        }
        let tn = t.elapsed().as_secs_f64() / 3.0;
        let mut h = e.pattern().zeros();
        e.hessian_deformed(s[0], s[0], &mut h).unwrap();
        let t = Instant::now();
        let mut ch = ShiftedCholesky::new(e.pattern().symbolic(), &[0, 1, 2, 4, 5, 8]).unwrap();
        let tcs = t.elapsed().as_secs_f64();
        let t = Instant::now();
        for _ in 0..3 {
            ch.factorize(&h, 0.0).unwrap();
        }
        let tc = t.elapsed().as_secs_f64() / 3.0;
        println!(
            "{dir}: n = {}, nnz = {}: mixed Hessian {:.1} ms, LU symbolic {:.1} ms numeric {:.1} ms; Cholesky symbolic {:.1} ms numeric {:.1} ms",
            3 * set.vertex_count(),
            e.pattern().nnz(),
            1e3 * th,
            1e3 * ts,
            1e3 * tn,
            1e3 * tcs,
            1e3 * tc
        );
    }
}
