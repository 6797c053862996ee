//! Wavefront OBJ loading (via `tobj`): all objects of a file merged into one
//! mesh, triangulated, with the file's UVs and normals where present.

use super::mesh::Mesh;
use glam::{Vec2, Vec3};
use std::path::Path;

/// Loads every model of an OBJ file. Errors are plain text for the caller to
/// wrap with the scene location.
pub fn load_obj(path: &Path) -> Result<Mesh, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    // Read within the mesh limit; materials are not used (the scene assigns them).
    let bytes = clothc_bundle::limits::read_limited(
        path,
        clothc_bundle::limits::MAX_MESH_FILE_BYTES,
        "an OBJ mesh",
    )?;
    let (models, _) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| e.to_string())?;
    let mut out = Mesh::default();
    for m in models {
        let mm = &m.mesh;
        let n = mm.positions.len() / 3;
        let mut part = Mesh {
            positions: mm
                .positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect(),
            indices: mm
                .indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
            ..Default::default()
        };
        if mm.normals.len() == 3 * n {
            part.normals = mm
                .normals
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect();
        }
        if mm.texcoords.len() == 2 * n {
            part.uvs = mm
                .texcoords
                .chunks_exact(2)
                .map(|p| Vec2::new(p[0], p[1]))
                .collect();
        }
        if part.indices.iter().flatten().any(|&i| i as usize >= n) {
            return Err(format!("object {:?} has a face index out of range", m.name));
        }
        part.complete();
        out.append(&part);
    }
    if out.indices.is_empty() {
        return Err("the file has no faces".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_quad_with_uvs() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("q.obj");
        std::fs::write(
            &p,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n",
        )
        .unwrap();
        let m = load_obj(&p).unwrap();
        assert_eq!(m.indices.len(), 2);
        assert!((m.area() - 1.0).abs() < 1e-6);
        assert!((m.normals[0] - Vec3::Z).length() < 1e-6);
        assert!((m.tangents[0].normalize() - Vec3::X).length() < 1e-5);
    }

    #[test]
    fn missing_file_is_an_error() {
        assert!(load_obj(Path::new("/nonexistent/x.obj")).is_err());
    }
}
