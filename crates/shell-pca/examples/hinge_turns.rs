//! How far the hinges of a mesh sequence turn: for two shapes (a path's
//! ends) or a path's frames in order, per step the hinges whose signed
//! dihedral angle turns by more than 90° and 150° (the turn reduced to
//! `(−π, π]`, as the bending energy sees it) and the three that turn most,
//! and the same for the first shape against the last.
//!
//! A hinge the two ends fold opposite ways (a registration's folded
//! triangles) can turn either way round, through flat or through the full
//! fold; a path that turns it by nearly `π` within one segment snaps it.
//! Measured on FAUST (session 38, README Performance): the `K = 8`
//! geodesics that take longest are mostly those between registrations that
//! differ by more than 150° at many hinges, whose coarse levels in `K`
//! snap hinges that the `K = 8` path turns the other way.
//!
//! ```text
//! cargo run --release -p shell-pca --example hinge_turns -- A.ply B.ply
//! cargo run --release -p shell-pca --example hinge_turns -- frames/frame_*.ply
//! ```

use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

use shell_energy::Topology;
use shell_energy::geometry::hinge_dihedral_angles;
use shell_pca::io::{LoadOptions, read_mesh};

fn main() {
    let files: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if files.len() < 2 {
        eprintln!("usage: hinge_turns A B [C …] (two shapes, or a path's frames in order)");
        std::process::exit(2);
    }
    let meshes: Vec<_> = files
        .iter()
        .map(|f| read_mesh(f, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    let first = &meshes[0];
    let topology = Topology::new(first.vertex_count(), &first.faces).expect("a valid topology");
    for (f, m) in files.iter().zip(&meshes) {
        assert_eq!(m.faces, first.faces, "{}: other connectivity", f.display());
    }
    let angles: Vec<Vec<f64>> = meshes
        .iter()
        .map(|m| hinge_dihedral_angles(&topology, &m.positions))
        .collect();
    println!("| step | hinges turning > 90° | > 150° | most turned (edge: vertices, degrees) |");
    println!("| --- | --- | --- | --- |");
    let steps = (0..angles.len() - 1).map(|i| (format!("{i} → {}", i + 1), i, i + 1));
    let ends = (angles.len() > 2).then(|| ("first → last".to_string(), 0, angles.len() - 1));
    for (label, a, b) in steps.chain(ends) {
        let mut turns: Vec<(f64, usize)> = angles[a]
            .iter()
            .zip(&angles[b])
            .map(|(x, y)| reduced_turn(*x, *y))
            .zip(0..)
            .collect();
        let over = |limit: f64| turns.iter().filter(|(t, _)| t.abs() > limit).count();
        let (right, wide) = (over(PI / 2.0), over(PI * 5.0 / 6.0));
        turns.sort_by(|x, y| y.0.abs().total_cmp(&x.0.abs()));
        let most: Vec<String> = turns
            .iter()
            .take(3)
            .map(|&(t, h)| {
                let hinge = &topology.hinges()[h];
                let [p, q] = topology.edges()[hinge.edge as usize];
                format!("{}: {p} {q}, {:+.0}", hinge.edge, t.to_degrees())
            })
            .collect();
        println!("| {label} | {right} | {wide} | {} |", most.join("; "));
    }
}

/// `to − from` reduced to `(−π, π]`.
fn reduced_turn(from: f64, to: f64) -> f64 {
    let t = (to - from).rem_euclid(TAU);
    if t > PI { t - TAU } else { t }
}
