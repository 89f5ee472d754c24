//! Renderer (work in progress).
