//! The scalar the kinematic and dynamic kernels are written against: `f64`, or four `f64` in
//! the SIMD lanes of one core ([`F64x4`]), so that four samples are integrated by one
//! instruction stream. nalgebra's matrices take either (its `SimdRealField`), and each kernel
//! is written once: with `T = f64` it is the scalar path itself, operation for operation.
//!
//! What cannot be written once is a check: a scalar path stops at the first bad value, a lane
//! path marks the lane and goes on with the others ([`LaneFaults`]).

use simba::simd::SimdRealField;

/// Four `f64` in SIMD lanes (simba's `wide` backend).
pub type F64x4 = simba::simd::WideF64x4;

/// The lanes of an [`F64x4`].
pub const LANES: usize = 4;

/// A real scalar of the kernels: `f64` (one lane) or [`F64x4`] (four).
pub trait Real: SimdRealField<Element = f64> + Copy {
    /// Lane `i`'s value (read in place: no round trip of the whole vector through memory).
    fn lane(&self, i: usize) -> f64;
    /// The scalar of lanes `f(0), f(1), ..` (built from one array, not lane by lane).
    fn from_lanes(f: impl Fn(usize) -> f64) -> Self;
    /// `c` in every lane.
    fn of(c: f64) -> Self {
        Self::splat(c)
    }
}

impl Real for f64 {
    fn lane(&self, _: usize) -> f64 {
        *self
    }
    fn from_lanes(f: impl Fn(usize) -> f64) -> Self {
        f(0)
    }
}

impl Real for F64x4 {
    fn lane(&self, i: usize) -> f64 {
        self.0.as_array()[i]
    }
    fn from_lanes(f: impl Fn(usize) -> f64) -> Self {
        Self::from([f(0), f(1), f(2), f(3)])
    }
}

/// Which lanes of a lane computation met a check that the scalar path would have stopped at,
/// and the first such error of each (the lane's other results are then meaningless).
#[derive(Debug, Clone, PartialEq)]
pub struct LaneFaults<E> {
    faults: [Option<E>; LANES],
}

impl<E> Default for LaneFaults<E> {
    fn default() -> Self {
        Self {
            faults: [None, None, None, None],
        }
    }
}

impl<E> LaneFaults<E> {
    /// Records `error` on `lane` unless the lane already has one (the first error stands).
    pub fn set(&mut self, lane: usize, error: E) {
        if let Some(slot) = self.faults.get_mut(lane) {
            slot.get_or_insert(error);
        }
    }
    /// Lane `lane`'s error, if any.
    pub fn get(&self, lane: usize) -> Option<&E> {
        self.faults.get(lane).and_then(Option::as_ref)
    }
    /// Whether lane `lane` is still good.
    pub fn ok(&self, lane: usize) -> bool {
        self.get(lane).is_none()
    }
    /// Whether every lane is good.
    pub fn none(&self) -> bool {
        self.faults.iter().all(Option::is_none)
    }
    /// The lanes' errors, in lane order.
    pub fn into_array(self) -> [Option<E>; LANES] {
        self.faults
    }
    /// Records every lane's error of `other`, as another kind of error, after this one's (the
    /// first error of a lane stands).
    pub fn merge<F>(&mut self, other: LaneFaults<F>)
    where
        E: From<F>,
    {
        for (l, e) in other.faults.into_iter().enumerate() {
            if let Some(e) = e {
                self.set(l, E::from(e));
            }
        }
    }
}
