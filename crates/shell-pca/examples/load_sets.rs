//! Loads every data set under `../shared/data` (or `SHELLPCA_DATA`) and
//! prints its size, topology and load time.

use std::path::PathBuf;
use std::time::Instant;

use shell_pca::io::{LoadOptions, load_mesh_set};

fn main() {
    let root = shell_pca::data::shared_data_dir("../shared/data")
        .expect("the data sets: ../shared/data or SHELLPCA_DATA");
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&root)
        .expect("data folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    for d in dirs {
        let t = Instant::now();
        match load_mesh_set(std::slice::from_ref(&d), &LoadOptions::default()) {
            Ok(s) => println!(
                "{:32} {:3} shapes {:6} vertices {:6} faces {:5} boundary edges  chi {:3}  {:.2}s {:?}",
                d.file_name().unwrap().to_string_lossy(),
                s.len(),
                s.vertex_count(),
                s.faces.len(),
                s.topology.boundary_edges().len(),
                s.topology.euler_characteristic(),
                t.elapsed().as_secs_f64(),
                s.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>()
            ),
            Err(e) => println!("{:32} error: {e}", d.file_name().unwrap().to_string_lossy()),
        }
    }
}
