//! Issue 2: mesh I/O. Every validation error from a small malformed file
//! written by the test, every reader variant, writer round trips and
//! atomic writes.

use std::path::{Path, PathBuf};

use shell_energy::TopologyError;
use shell_pca::io::{
    LoadOptions, LoadWarning, MeshError, load_mesh_set, read_mesh, read_polygon_mesh,
    write_atomically, write_mesh,
};

const SQUARE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";

fn write(dir: &Path, name: &str, content: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

fn read(p: &Path) -> Result<shell_pca::io::Mesh, MeshError> {
    read_mesh(p, &LoadOptions::default())
}

fn set(paths: &[PathBuf]) -> Result<shell_pca::io::MeshSet, MeshError> {
    load_mesh_set(paths, &LoadOptions::default())
}

#[test]
fn obj_reader_keeps_file_order_and_handles_index_forms() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "a.obj",
        b"# comment\nv 0 0 0\nv 1 0 0 1.0\nvt 0 0\nvn 0 0 1\nv 1 1 0\nv 0 1 0\n\
          g group\nusemtl x\nf 4/1/1 1/1/1 3/1/1\nf -3//1 -2//1 -4//1\n",
    );
    let m = read(&p).unwrap();
    assert_eq!(
        m.positions,
        vec![0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.]
    );
    assert_eq!(m.faces, vec![[3, 0, 2], [1, 2, 0]]);
}

#[test]
fn errors_name_the_file_and_line() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "bad.obj", b"v 0 0 0\nv 1 zero 0\n");
    match read(&p) {
        Err(MeshError::Syntax {
            path,
            line: 2,
            message,
        }) => {
            assert_eq!(path, p);
            assert!(message.contains("zero"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let p = write(
        d.path(),
        "bad2.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
    );
    assert!(matches!(read(&p), Err(MeshError::Syntax { line: 4, .. })));
    let p = write(
        d.path(),
        "zero.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
    );
    assert!(matches!(read(&p), Err(MeshError::Syntax { line: 4, .. })));
    let e = read(&p).unwrap_err().to_string();
    assert!(e.contains("zero.obj:4"), "{e}");
}

#[test]
fn index_out_of_range_names_the_face() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "a.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 7\n",
    );
    assert!(matches!(
        read(&p),
        Err(MeshError::IndexOutOfRange {
            face: 1,
            vertex: 6,
            vertex_count: 3,
            ..
        })
    ));
    let p = write(
        d.path(),
        "a.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
    );
    assert!(matches!(
        read(&p),
        Err(MeshError::IndexOutOfRange {
            face: 0,
            vertex: 3,
            ..
        })
    ));
    let p = write(
        d.path(),
        "a.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
          property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
          0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n",
    );
    assert!(matches!(
        read(&p),
        Err(MeshError::IndexOutOfRange {
            face: 0,
            vertex: -1,
            ..
        })
    ));
}

#[test]
fn topology_errors_name_the_element_and_file() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "rep.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n");
    match read(&p) {
        Err(MeshError::Topology {
            path,
            source:
                TopologyError::RepeatedVertex {
                    face: 0, vertex: 1, ..
                },
        }) => assert_eq!(path, p),
        other => panic!("{other:?}"),
    }
    let p = write(
        d.path(),
        "nm.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    );
    match read(&p) {
        Err(MeshError::Topology {
            source: TopologyError::NonManifoldEdge { edge, faces },
            ..
        }) => {
            assert_eq!(edge, [0, 1]);
            assert_eq!(faces, vec![0, 1, 2]);
        }
        other => panic!("{other:?}"),
    }
    let p = write(
        d.path(),
        "unref.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\n",
    );
    assert!(matches!(
        read(&p),
        Err(MeshError::Topology {
            source: TopologyError::UnreferencedVertex { vertex: 3 },
            ..
        })
    ));
}

#[test]
fn non_finite_empty_and_unsupported() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "nan.obj",
        b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n",
    );
    assert!(matches!(
        read(&p),
        Err(MeshError::NonFinite { vertex: 1, .. })
    ));
    let p = write(
        d.path(),
        "inf.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n",
    );
    assert!(matches!(
        read(&p),
        Err(MeshError::NonFinite { vertex: 1, .. })
    ));
    let p = write(d.path(), "empty.obj", b"# nothing\n");
    assert!(matches!(
        read(&p),
        Err(MeshError::Empty {
            vertices: 0,
            faces: 0,
            ..
        })
    ));
    let p = write(d.path(), "nofaces.obj", b"v 0 0 0\n");
    assert!(matches!(
        read(&p),
        Err(MeshError::Empty {
            vertices: 1,
            faces: 0,
            ..
        })
    ));
    let p = write(d.path(), "mesh.stl", b"solid\n");
    assert!(matches!(read(&p), Err(MeshError::UnsupportedFormat { .. })));
    assert!(matches!(
        read(&d.path().join("missing.obj")),
        Err(MeshError::Io { .. })
    ));
    let p = write(d.path(), "line.obj", b"v 0 0 0\nv 1 0 0\nf 1 2\n");
    assert!(matches!(
        read(&p),
        Err(MeshError::ShortPolygon {
            face: 0,
            corners: 2,
            ..
        })
    ));
}

#[test]
fn truncated_files_say_where_they_end() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "t.off", b"OFF\n4 2 0\n0 0 0\n1 0 0\n");
    match read(&p) {
        Err(MeshError::Truncated { message, .. }) => {
            assert!(message.contains("2 of 4 vertices"), "{message}")
        }
        other => panic!("{other:?}"),
    }
    let header = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
                   property float y\nproperty float z\nelement face 1\n\
                   property list uchar int vertex_indices\nend_header\n";
    let mut bytes = header.to_vec();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1.] {
        bytes.extend_from_slice(&v.to_le_bytes());
    } // one float short
    let p = write(d.path(), "t.ply", &bytes);
    match read(&p) {
        Err(MeshError::Truncated { message, .. }) => {
            assert!(
                message.contains(&format!("byte {}", bytes.len())),
                "{message}"
            );
            assert!(message.contains("vertex 2"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let p = write(
        d.path(),
        "h.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\n",
    );
    assert!(matches!(read(&p), Err(MeshError::Truncated { .. })));
    let p = write(
        d.path(),
        "k.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty quux x\nend_header\n",
    );
    assert!(matches!(read(&p), Err(MeshError::Syntax { line: 4, .. })));
    let p = write(
        d.path(),
        "a.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
          property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
          0 0 0\n1 0 0\n",
    );
    match read(&p) {
        Err(MeshError::Truncated { message, .. }) => {
            assert!(message.contains("2 of 3 vertex"), "{message}")
        }
        other => panic!("{other:?}"),
    }
}

/// A PLY of the unit square (two triangles) in the given format, with extra
/// properties and an extra element that the reader must skip.
fn square_ply(format: &str, big: bool, coord: &str, count: &str, index: &str) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment test\nelement vertex 4\nproperty {coord} x\n\
         property {coord} y\nproperty {coord} z\nproperty uchar red\n\
         element face 2\nproperty list {count} {index} vertex_indices\nproperty float quality\n\
         element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    )
    .into_bytes();
    let verts = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]];
    let faces = [[0u8, 1, 2], [0, 2, 3]];
    if format == "ascii" {
        for v in verts {
            out.extend(format!("{} {} {} 255\n", v[0], v[1], v[2]).bytes());
        }
        for f in faces {
            out.extend(format!("3 {} {} {} 0.5\n", f[0], f[1], f[2]).bytes());
        }
        out.extend(b"0 1\n");
        return out;
    }
    let put = |out: &mut Vec<u8>, ty: &str, v: f64| {
        let mut b: Vec<u8> = match ty {
            "float" => (v as f32).to_le_bytes().to_vec(),
            "double" => v.to_le_bytes().to_vec(),
            "int" => (v as i32).to_le_bytes().to_vec(),
            "uint" => (v as u32).to_le_bytes().to_vec(),
            "short" => (v as i16).to_le_bytes().to_vec(),
            "uchar" => vec![v as u8],
            _ => unreachable!(),
        };
        if big {
            b.reverse();
        }
        out.extend(b);
    };
    for v in verts {
        for c in v {
            put(&mut out, coord, c as f64);
        }
        put(&mut out, "uchar", 255.0);
    }
    for f in faces {
        put(&mut out, count, 3.0);
        for i in f {
            put(&mut out, index, i as f64);
        }
        put(&mut out, "float", 0.5);
    }
    put(&mut out, "int", 0.0);
    put(&mut out, "int", 1.0);
    out
}

#[test]
fn ply_variants_all_read_the_same_mesh() {
    let d = tempfile::tempdir().unwrap();
    let variants = [
        ("ascii", false, "float", "uchar", "int"),
        ("ascii", false, "int", "int", "int"),
        ("binary_little_endian", false, "float", "uchar", "int"),
        ("binary_little_endian", false, "double", "int", "uint"),
        ("binary_big_endian", false, "double", "uchar", "int"),
        ("binary_big_endian", true, "float", "int", "uint"),
        ("binary_big_endian", true, "short", "uchar", "int"),
    ];
    for (k, (format, big, coord, count, index)) in variants.iter().enumerate() {
        let big = *big || format.contains("big");
        let p = write(
            d.path(),
            &format!("v{k}.ply"),
            &square_ply(format, big, coord, count, index),
        );
        let m = read(&p).unwrap_or_else(|e| panic!("{format} {coord} {count} {index}: {e}"));
        assert_eq!(
            m.positions,
            vec![0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.],
            "variant {k}"
        );
        assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]], "variant {k}");
    }
}

#[test]
fn writers_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let (pos, faces) = shell_pca::synthetic::icosphere(1);
    // Coordinates that are not exactly representable in decimal or f32.
    let pos: Vec<f64> = pos.iter().map(|v| v * std::f64::consts::PI / 3.0).collect();
    for ext in ["obj", "ply"] {
        let p = d.path().join(format!("s.{ext}"));
        write_mesh(&p, &pos, &faces).unwrap();
        let m = read(&p).unwrap();
        assert_eq!(m.positions, pos, "{ext} is bit-exact");
        assert_eq!(m.faces, faces);
    }
    let p = d.path().join("s.glb");
    write_mesh(&p, &pos, &faces).unwrap();
    let m = read(&p).unwrap();
    let f32ed: Vec<f64> = pos.iter().map(|&v| v as f32 as f64).collect();
    assert_eq!(m.positions, f32ed, "glb stores f32");
    assert_eq!(m.faces, faces);
    // Naming a mesh that does not exist lists the meshes there are.
    let named = read_polygon_mesh(
        &p,
        &LoadOptions {
            gltf_mesh: Some("torso".into()),
            ..Default::default()
        },
    );
    assert!(matches!(named, Err(MeshError::Gltf { .. })));
    // Nothing but the three files (no temporaries) is left.
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 3);
}

#[test]
fn gltf_json_with_external_buffer_reads() {
    let d = tempfile::tempdir().unwrap();
    let mut bin = Vec::new();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    for i in [0u16, 1, 2] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    bin.extend_from_slice(&[0, 0]);
    std::fs::write(d.path().join("tri.bin"), &bin).unwrap();
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"tri.bin","byteLength":44}],
      "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],
      "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                   {"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],
      "meshes":[{"name":"other","primitives":[{"attributes":{"POSITION":0},"mode":0}]},
                {"name":"tri","primitives":[{"attributes":{"POSITION":0},"indices":1}]}]}"#;
    let p = write(d.path(), "tri.gltf", json.as_bytes());
    // The first mesh has points, not triangles: refused with a reason.
    assert!(matches!(read(&p), Err(MeshError::Gltf { .. })));
    let m = read_mesh(
        &p,
        &LoadOptions {
            gltf_mesh: Some("tri".into()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(m.faces, vec![[0, 1, 2]]);
    assert_eq!(m.positions[3], 1.0);
}

#[test]
fn atomic_write_leaves_old_file_on_failure() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "keep.obj", SQUARE_OBJ.as_bytes());
    let r = write_atomically(&p, |w| {
        use std::io::Write;
        w.write_all(b"partial")?;
        Err(std::io::Error::other("disk full"))
    });
    assert!(matches!(r, Err(MeshError::Io { .. })));
    assert_eq!(std::fs::read_to_string(&p).unwrap(), SQUARE_OBJ);
    assert_eq!(
        std::fs::read_dir(d.path()).unwrap().count(),
        1,
        "no temporary left behind"
    );
    let bad = write_mesh(&d.path().join("no/such/dir/x.ply"), &[0.0; 9], &[[0, 1, 2]]);
    assert!(matches!(bad, Err(MeshError::Io { .. })));
    let bad = write_mesh(&d.path().join("x.ply"), &[0.0; 6], &[[0, 1, 2]]);
    assert!(matches!(bad, Err(MeshError::Write { .. })));
}

#[test]
fn sets_check_correspondence() {
    let d = tempfile::tempdir().unwrap();
    let a = write(d.path(), "a.obj", SQUARE_OBJ.as_bytes());
    let b = write(d.path(), "b.obj", b"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n");
    assert!(matches!(
        set(&[a.clone(), b.clone()]),
        Err(MeshError::VertexCountMismatch {
            expected: 4,
            found: 3,
            ..
        })
    ));
    let c = write(
        d.path(),
        "c.obj",
        b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf 1 2 4\n",
    );
    assert!(matches!(
        set(&[a.clone(), c]),
        Err(MeshError::FaceCountMismatch {
            expected: 2,
            found: 3,
            ..
        })
    ));
    let e = write(
        d.path(),
        "e.obj",
        b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 3 4 1\n",
    );
    match set(&[a.clone(), e.clone()]) {
        Err(MeshError::FaceMismatch {
            face,
            expected,
            found,
            path,
            first,
        }) => {
            assert_eq!((face, expected, found), (1, vec![0, 2, 3], vec![2, 3, 0]));
            assert_eq!((path, first), (e, a.clone()));
        }
        other => panic!("{other:?}"),
    }
    // Zero area in any shape of a set (all are reference shapes).
    let z = write(
        d.path(),
        "z.obj",
        b"v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
    );
    match set(&[a.clone(), z.clone()]) {
        Err(MeshError::ZeroAreaFace { face: 0, path, .. }) => assert_eq!(path, z),
        other => panic!("{other:?}"),
    }
}

#[test]
fn folders_load_in_natural_order_and_polygons_are_fan_triangulated() {
    let d = tempfile::tempdir().unwrap();
    for (k, name) in ["10.obj", "2.obj", "1.obj"].iter().enumerate() {
        let z = k as f64 * 0.1;
        let text = format!("v 0 0 0\nv 1 0 {z}\nv 1 1 0\nv 0 1 0\nv 2 0 0\nf 1 2 3 4\nf 2 5 3\n");
        write(d.path(), name, text.as_bytes());
    }
    write(d.path(), "notes.txt", b"not a mesh");
    let s = set(&[d.path().to_path_buf()]).unwrap();
    let names: Vec<String> = s
        .paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into())
        .collect();
    assert_eq!(names, ["1.obj", "2.obj", "10.obj"]);
    assert_eq!(s.faces, vec![[0, 1, 2], [0, 2, 3], [1, 4, 2]]);
    assert!(matches!(
        s.warnings[..],
        [LoadWarning::Triangulated {
            polygons: 1,
            triangles: 3,
            ..
        }]
    ));
    // 1.obj was written third (z = 0.2).
    assert_eq!(s.shapes[0][5], 0.2);
    let empty = tempfile::tempdir().unwrap();
    assert!(matches!(
        set(&[empty.path().to_path_buf()]),
        Err(MeshError::EmptySet { .. })
    ));
}

/// Written outputs are ordinary files (0644), not the temp file's 0600.
#[cfg(unix)]
#[test]
fn atomic_writes_are_readable_by_others() {
    use std::os::unix::fs::PermissionsExt;
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("out.ply");
    write_mesh(
        &p,
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        &[[0, 1, 2]],
    )
    .unwrap();
    let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o644, "{mode:o}");
}
