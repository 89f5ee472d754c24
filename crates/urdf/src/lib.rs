//! URDF loader (work in progress).
