//! Writes the convex hull of an STL mesh as a binary STL (the loader hulls every collision mesh
//! anyway; shipping the hull keeps assets small and loading fast).
//!
//! `cargo run --release -p phaselora-urdf --example stl_hull -- IN.stl OUT.stl`

use phaselora_urdf::mesh::read_stl_vertices;
use rapier3d::parry::math::Vector3;
use rapier3d::parry::transformation::try_convex_hull;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: stl_hull IN.stl OUT.stl  (writes the convex hull of IN as binary STL)");
        std::process::exit(2);
    }
    let bytes = std::fs::read(&args[1]).unwrap_or_else(|e| {
        eprintln!("{}: {e}", args[1]);
        std::process::exit(1)
    });
    let vertices = read_stl_vertices(&bytes).unwrap_or_else(|e| {
        eprintln!("{}: {e}", args[1]);
        std::process::exit(1)
    });
    let points: Vec<Vector3> = vertices
        .iter()
        .map(|v| Vector3::new(v[0], v[1], v[2]))
        .collect();
    let (hull_points, triangles) = try_convex_hull(&points).unwrap_or_else(|e| {
        eprintln!("{}: no convex hull: {e:?}", args[1]);
        std::process::exit(1)
    });
    let mut out = Vec::with_capacity(84 + 50 * triangles.len());
    let mut header = [0u8; 80];
    let note = b"convex hull written by phaselora stl_hull";
    header[..note.len()].copy_from_slice(note);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in &triangles {
        let [a, b, c] = t.map(|i| hull_points[i as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for p in [n, a, b, c] {
            for v in [p.x, p.y, p.z] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    let tmp = format!("{}.tmp", args[2]);
    std::fs::write(&tmp, &out)
        .and_then(|_| std::fs::rename(&tmp, &args[2]))
        .unwrap_or_else(|e| {
            eprintln!("{}: {e}", args[2]);
            std::process::exit(1)
        });
    println!(
        "{}: {} vertices -> hull with {} vertices, {} triangles",
        args[1],
        vertices.len(),
        hull_points.len(),
        triangles.len()
    );
}
