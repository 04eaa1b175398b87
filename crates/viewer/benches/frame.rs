//! The viewer's per-frame CPU work on a 30k-vertex model (a bent tube,
//! 30 002 vertices, 60 000 faces): the shape at given mode coefficients,
//! a colour field, and the GPU vertex array — what runs every frame while a
//! mode animates (the GPU upload is not included).

use criterion::{Criterion, criterion_group, criterion_main};
use shell_pca::model::{BuildOptions, ModelKind, build_model};
use shell_pca::shell_energy::ShellParams;
use shellpca_viewer::colour::{Field, FieldBuffers};
use shellpca_viewer::mesh::SoupBuilder;
use shellpca_viewer::scene::{LoadedModel, PathKind};

fn model_30k() -> LoadedModel {
    let shapes: Vec<Vec<f64>> = [(0.0, 0.0), (0.5, 0.3), (0.9, 1.2), (0.4, 2.5)]
        .iter()
        .map(|&(angle, azimuth)| {
            shell_pca::synthetic::bent_tube(120, 249, 4.0, 0.4, 0.6, angle, azimuth).0
        })
        .collect();
    let faces = shell_pca::synthetic::bent_tube(120, 249, 4.0, 0.4, 0.6, 0.0, 0.0).1;
    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let options = BuildOptions::new(ModelKind::Euclidean, ShellParams::for_shape(&shapes[0]));
    let model = build_model(&refs, &faces, &options, |_| {}).unwrap();
    LoadedModel::new("tube-30k", model).unwrap()
}

fn frame(c: &mut Criterion) {
    let m = model_30k();
    assert_eq!(m.vertex_count(), 30_002);
    let coeffs = [1.3, -0.4, 0.7];
    let mut shape = Vec::new();
    let mut fields = FieldBuffers::default();
    let mut soup = SoupBuilder::default();
    for field in [Field::None, Field::Membrane, Field::Bending] {
        c.bench_function(
            &format!("frame 30k vertices, colour {}", field.name()),
            |b| {
                b.iter(|| {
                    m.shape_into(&coeffs, PathKind::Linear, &mut shape);
                    fields.evaluate(&m, &shape, field).unwrap();
                    let max = fields.quantile(shellpca_viewer::colour::AUTO_QUANTILE);
                    soup.build(&shape, &m.model.faces, field, &fields.values, max);
                    soup.vertices.len()
                })
            },
        );
    }
}

criterion_group!(benches, frame);
criterion_main!(benches);
