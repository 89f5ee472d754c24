//! A minimal STL reader (binary and ASCII): vertices only, for convex-hull colliders.

/// Why an STL file could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StlError(pub String);

impl std::fmt::Display for StlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for StlError {}

/// Reads the triangle vertices of an STL file (3 per triangle, in file units).
///
/// A file is binary when its length is exactly `84 + 50 n` for the triangle count `n` in its
/// header (binary files may also start with `solid`), ASCII otherwise.
pub fn read_stl_vertices(bytes: &[u8]) -> Result<Vec<[f32; 3]>, StlError> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        if 84 + 50 * n == bytes.len() as u64 {
            return Ok(read_binary(&bytes[84..], n as usize));
        }
    }
    let text = std::str::from_utf8(bytes)
        .map_err(|_| StlError("neither a binary STL (size mismatch) nor ASCII text".into()))?;
    read_ascii(text)
}

fn read_binary(body: &[u8], n: usize) -> Vec<[f32; 3]> {
    let mut out = Vec::with_capacity(3 * n);
    for tri in body.chunks_exact(50).take(n) {
        // 12 bytes normal, then 3 vertices of 3 little-endian f32, then 2 attribute bytes.
        for v in 0..3 {
            let mut p = [0.0f32; 3];
            for (c, slot) in p.iter_mut().enumerate() {
                let o = 12 + 12 * v + 4 * c;
                *slot = f32::from_le_bytes([tri[o], tri[o + 1], tri[o + 2], tri[o + 3]]);
            }
            out.push(p);
        }
    }
    out
}

fn read_ascii(text: &str) -> Result<Vec<[f32; 3]>, StlError> {
    if !text.trim_start().starts_with("solid") {
        return Err(StlError("ASCII STL must start with 'solid'".into()));
    }
    let mut out = Vec::new();
    let mut tokens = text.split_whitespace();
    while let Some(tok) = tokens.next() {
        if tok == "vertex" {
            let mut p = [0.0f32; 3];
            for slot in &mut p {
                let t = tokens
                    .next()
                    .ok_or_else(|| StlError("truncated vertex".into()))?;
                *slot = t
                    .parse()
                    .map_err(|_| StlError(format!("bad vertex coordinate '{t}'")))?;
            }
            out.push(p);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary_tetra() -> Vec<u8> {
        let pts = [[0.0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]];
        let tris = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let mut b = vec![b's'; 80];
        b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0u8; 12]);
            for i in t {
                for c in pts[i] {
                    b.extend_from_slice(&c.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0, 0]);
        }
        b
    }

    #[test]
    fn reads_binary_even_if_header_says_solid() {
        let v = read_stl_vertices(&binary_tetra()).unwrap();
        assert_eq!(v.len(), 12);
        assert_eq!(v[4], [1.0, 0.0, 0.0]);
    }

    #[test]
    fn reads_ascii() {
        let s = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let v = read_stl_vertices(s.as_bytes()).unwrap();
        assert_eq!(v, vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]]);
    }

    #[test]
    fn rejects_garbage_without_panicking() {
        assert!(read_stl_vertices(&[0xff; 10]).is_err());
        assert!(read_stl_vertices(b"solid x vertex 1 2").is_err());
        assert!(read_stl_vertices(b"hello").is_err());
    }
}
