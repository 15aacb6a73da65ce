//! Wavefront OBJ reading and deterministic writing, with one named object per part.
//!
//! Written files hold positions with 6 decimals (micrometres) and 1-based faces; the same mesh
//! always gives the same bytes, which `graspbench assets --check` relies on.

use std::fmt::Write as _;
use std::path::Path;

use super::mesh::TriMesh;
use crate::error::InputError;
use crate::math::Vec3;

/// One named part of an OBJ file (`o name`).
#[derive(Clone, Debug, PartialEq)]
pub struct ObjPart {
    /// The object name (`o` line), or `default` before any.
    pub name: String,
    /// The part's triangles.
    pub mesh: TriMesh,
}

/// Formats parts as OBJ text: a comment header, then `o`, `v` and `f` lines per part.
pub fn write_obj(header: &str, parts: &[ObjPart]) -> String {
    let mut out = String::new();
    for line in header.lines() {
        let _ = writeln!(out, "# {line}");
    }
    let mut base = 1u32;
    for part in parts {
        let _ = writeln!(out, "o {}", part.name);
        for p in &part.mesh.positions {
            let _ = writeln!(out, "v {} {} {}", fmt6(p.x), fmt6(p.y), fmt6(p.z));
        }
        for t in &part.mesh.triangles {
            let _ = writeln!(out, "f {} {} {}", t[0] + base, t[1] + base, t[2] + base);
        }
        base += part.mesh.positions.len() as u32;
    }
    out
}

/// Fixed 6-decimal formatting without a negative zero.
fn fmt6(x: f32) -> String {
    let s = format!("{:.6}", x);
    if s == "-0.000000" { "0.000000".to_string() } else { s }
}

/// Parses OBJ text into parts; faces with more than three corners are fanned into triangles.
pub fn parse_obj(path: &Path, text: &str) -> Result<Vec<ObjPart>, InputError> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut parts: Vec<(String, Vec<[u32; 3]>)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let field = || format!("line {line_no}");
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut c = [0f32; 3];
                for v in &mut c {
                    *v = it.next().and_then(|s| s.parse().ok()).filter(|x: &f32| x.is_finite()).ok_or_else(|| {
                        InputError::new(path, field(), "expected `v x y z` with three finite numbers")
                    })?;
                }
                positions.push(Vec3::from_array(c));
            }
            Some("o") | Some("g") => {
                let name = it.collect::<Vec<_>>().join(" ");
                parts.push((if name.is_empty() { "default".into() } else { name }, Vec::new()));
            }
            Some("f") => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let k: i64 =
                        first.parse().map_err(|_| InputError::new(path, field(), format!("bad face index `{tok}`")))?;
                    let k = if k < 0 { positions.len() as i64 + k } else { k - 1 };
                    if k < 0 || k as usize >= positions.len() {
                        return Err(InputError::new(
                            path,
                            field(),
                            format!("face index {tok} refers to no vertex defined so far"),
                        ));
                    }
                    idx.push(k as u32);
                }
                if idx.len() < 3 {
                    return Err(InputError::new(path, field(), "a face needs at least three vertices"));
                }
                if parts.is_empty() {
                    parts.push(("default".into(), Vec::new()));
                }
                let tris = &mut parts.last_mut().expect("pushed above").1;
                for k in 1..idx.len() - 1 {
                    tris.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    // Re-index each part over only the vertices it uses, in file order (so that a written
    // file reads back to the same mesh).
    let mut out = Vec::new();
    for (name, tris) in parts {
        if tris.is_empty() {
            continue;
        }
        let mut used: Vec<u32> = tris.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        let local = |g: u32| used.binary_search(&g).expect("collected above") as u32;
        let mesh = TriMesh {
            positions: used.iter().map(|&g| positions[g as usize]).collect(),
            triangles: tris.iter().map(|t| [local(t[0]), local(t[1]), local(t[2])]).collect(),
        };
        out.push(ObjPart { name, mesh });
    }
    if out.is_empty() {
        return Err(InputError::new(path, "", "the OBJ file holds no faces"));
    }
    Ok(out)
}

/// Reads an OBJ file into parts.
pub fn read_obj(path: &Path) -> Result<Vec<ObjPart>, InputError> {
    parse_obj(path, &crate::error::read_text(path)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_parts_and_geometry() {
        let a = TriMesh::cuboid(Vec3::new(0.1, 0.2, 0.3));
        let b = TriMesh::cylinder(0.02, 0.05, 12);
        let parts = vec![ObjPart { name: "a".into(), mesh: a.clone() }, ObjPart { name: "b".into(), mesh: b.clone() }];
        let text = write_obj("test", &parts);
        let back = parse_obj(Path::new("t.obj"), &text).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].name, "a");
        assert_eq!(back[1].mesh.triangles.len(), b.triangles.len());
        assert!((back[1].mesh.volume_m3() - b.volume_m3()).abs() < 1e-8);
        assert_eq!(write_obj("test", &back), text, "writing is deterministic");
    }

    #[test]
    fn bad_index_names_the_line() {
        let err = parse_obj(Path::new("m.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap_err();
        assert_eq!(err.field, "line 3");
    }
}
