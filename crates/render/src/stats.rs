//! What the last render drew, per camera (for tests and benchmarks).

/// Counts of one camera of the last batch ([`Renderer::last_stats`](crate::Renderer::last_stats)).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CameraStats {
    /// Index of the world in the batch.
    pub world: usize,
    /// Camera name.
    pub camera: String,
    /// Triangles handed to the rasteriser (after culling and levels of detail).
    pub triangles: usize,
    /// Objects drawn as their proxy (`Renderer::set_proxy_pixels`).
    pub proxies: usize,
}
