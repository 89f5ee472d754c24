//! Observation and action spaces (Gymnasium's `spaces.Box` and `spaces.Dict`).

use rand::Rng;
use std::collections::BTreeMap;

/// Invalid space definitions.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SpaceError {
    /// `low`, `high` and the product of `shape` disagree in length.
    #[error("box space: low has {low} elements, high has {high}, shape {shape:?} holds {expected}")]
    LengthMismatch {
        /// Length of `low`.
        low: usize,
        /// Length of `high`.
        high: usize,
        /// The shape.
        shape: Vec<usize>,
        /// Product of the shape.
        expected: usize,
    },
    /// `low[i] > high[i]` or a bound is NaN.
    #[error("box space: bound {index} is invalid (low {low}, high {high})")]
    InvalidBound {
        /// Flat element index.
        index: usize,
        /// Lower bound.
        low: f32,
        /// Upper bound.
        high: f32,
    },
}

/// A (possibly unbounded) box in R^n: `low[i] <= x[i] <= high[i]`, stored flat in row-major order
/// with a logical `shape`. Infinite bounds are allowed (`f32::INFINITY`).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSpace {
    low: Vec<f32>,
    high: Vec<f32>,
    shape: Vec<usize>,
}

impl BoxSpace {
    /// A box with per-element bounds and a shape whose product is `low.len()`.
    pub fn new(low: Vec<f32>, high: Vec<f32>, shape: Vec<usize>) -> Result<Self, SpaceError> {
        let expected: usize = shape.iter().product();
        if low.len() != high.len() || low.len() != expected {
            return Err(SpaceError::LengthMismatch {
                low: low.len(),
                high: high.len(),
                shape,
                expected,
            });
        }
        for (index, (&l, &h)) in low.iter().zip(&high).enumerate() {
            if l.is_nan() || h.is_nan() || l > h {
                return Err(SpaceError::InvalidBound {
                    index,
                    low: l,
                    high: h,
                });
            }
        }
        Ok(Self { low, high, shape })
    }

    /// A box of the given shape with the same scalar bounds everywhere.
    pub fn uniform(low: f32, high: f32, shape: Vec<usize>) -> Result<Self, SpaceError> {
        let n = shape.iter().product();
        Self::new(vec![low; n], vec![high; n], shape)
    }

    /// Lower bounds (flat).
    pub fn low(&self) -> &[f32] {
        &self.low
    }
    /// Upper bounds (flat).
    pub fn high(&self) -> &[f32] {
        &self.high
    }
    /// Logical shape.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }
    /// Number of scalar elements.
    pub fn len(&self) -> usize {
        self.low.len()
    }
    /// True for a zero-element box.
    pub fn is_empty(&self) -> bool {
        self.low.is_empty()
    }

    /// Whether `x` has the right length, is finite where the bounds are, and lies in the box.
    /// NaN is never contained.
    pub fn contains(&self, x: &[f32]) -> bool {
        x.len() == self.len()
            && x.iter()
                .zip(self.low.iter().zip(&self.high))
                .all(|(&v, (&l, &h))| !v.is_nan() && v >= l && v <= h)
    }

    /// Clips `x` into the box in place; returns whether any element changed. NaN stays NaN
    /// (callers must reject non-finite input before clipping).
    pub fn clip(&self, x: &mut [f32]) -> bool {
        let mut changed = false;
        for (v, (&l, &h)) in x.iter_mut().zip(self.low.iter().zip(&self.high)) {
            let c = v.clamp(l, h);
            if c != *v && !v.is_nan() {
                *v = c;
                changed = true;
            }
        }
        changed
    }

    /// Samples a point as Gymnasium does: uniform on bounded coordinates, standard normal on
    /// unbounded ones, `low + Exp(1)` / `high - Exp(1)` on half-bounded ones.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f32> {
        self.low
            .iter()
            .zip(&self.high)
            .map(|(&l, &h)| match (l.is_finite(), h.is_finite()) {
                (true, true) => {
                    if l == h {
                        l
                    } else {
                        rng.random_range(l..=h)
                    }
                }
                (false, false) => standard_normal(rng),
                (true, false) => l + exp1(rng),
                (false, true) => h - exp1(rng),
            })
            .collect()
    }
}

fn exp1<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    let u: f32 = rng.random_range(f32::EPSILON..1.0);
    -u.ln()
}

fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    // Box-Muller; deterministic given the generator.
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// A space: a box, or a named, ordered collection of spaces (Gymnasium's `Dict`).
#[derive(Debug, Clone, PartialEq)]
pub enum Space {
    /// A box of reals.
    Box(BoxSpace),
    /// Images: `height x width x channels` bytes in `0..=255`, rows top to bottom.
    Image {
        /// Rows.
        height: usize,
        /// Columns.
        width: usize,
        /// Channels (3 = RGB).
        channels: usize,
    },
    /// Named sub-spaces in key order.
    Dict(BTreeMap<String, Space>),
}

impl Space {
    /// The box, if this is one.
    pub fn as_box(&self) -> Option<&BoxSpace> {
        match self {
            Space::Box(b) => Some(b),
            _ => None,
        }
    }
    /// A sub-space of a dict by key.
    pub fn get(&self, key: &str) -> Option<&Space> {
        match self {
            Space::Dict(m) => m.get(key),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn contains_and_clip() {
        let b = BoxSpace::uniform(-1.0, 1.0, vec![3]).unwrap();
        assert!(b.contains(&[0.0, 1.0, -1.0]));
        assert!(!b.contains(&[0.0, 1.5, 0.0]));
        assert!(!b.contains(&[0.0, f32::NAN, 0.0]));
        assert!(!b.contains(&[0.0, 0.0]));
        let mut x = [2.0, -0.5, -3.0];
        assert!(b.clip(&mut x));
        assert_eq!(x, [1.0, -0.5, -1.0]);
        let mut y = [0.1, 0.2, 0.3];
        assert!(!b.clip(&mut y));
    }

    #[test]
    fn sample_is_inside_and_seeded() {
        let b = BoxSpace::new(
            vec![-1.0, 0.0, f32::NEG_INFINITY],
            vec![1.0, 0.0, f32::INFINITY],
            vec![3],
        )
        .unwrap();
        let mut r1 = rand::rngs::StdRng::seed_from_u64(3);
        let mut r2 = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..100 {
            let a = b.sample(&mut r1);
            assert!(b.contains(&a), "{a:?}");
            assert_eq!(a, b.sample(&mut r2));
            assert_eq!(a[1], 0.0);
        }
    }

    #[test]
    fn bad_boxes_are_rejected() {
        assert!(matches!(
            BoxSpace::new(vec![0.0], vec![1.0, 2.0], vec![1]),
            Err(SpaceError::LengthMismatch { .. })
        ));
        assert_eq!(
            BoxSpace::new(vec![2.0], vec![1.0], vec![1]),
            Err(SpaceError::InvalidBound {
                index: 0,
                low: 2.0,
                high: 1.0
            })
        );
    }
}
