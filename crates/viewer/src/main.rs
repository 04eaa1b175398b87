//! `shellpca-viewer`: placeholder until the viewer issue lands (egui + wgpu,
//! desktop and browser). It says so and exits with status 2.

fn main() -> std::process::ExitCode {
    eprintln!(
        "shellpca-viewer is not built yet: the interactive viewer (egui + wgpu) \
         arrives with the viewer issue. Meshes written by `shellpca` open in any \
         mesh viewer (OBJ/PLY/GLB) meanwhile."
    );
    std::process::ExitCode::from(2)
}
