//! Set points: a fixed `X_d`, a schedule of set points over time, or a path. The reference is
//! an input of the law (in its [`super::Observation`]), not part of it, so the same law follows
//! any target and a runner can record `X_d` without asking the law. Written once for any task
//! dimension `D`: a platform's pose adds its orientation `psi`, held or turning along a path
//! ([`Heading`]).

use nalgebra::{SVector, Vector2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One set point of a schedule, active from `t` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetPoint<const D: usize = 2> {
    /// Start time in s.
    pub t: f64,
    /// The task coordinates: m (and rad for a platform's orientation).
    pub x: SVector<f64, D>,
}

/// A target that cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TargetError {
    /// A schedule with no point.
    #[error("the schedule is empty")]
    Empty,
    /// A trajectory parameter out of its range.
    #[error("{field}: {reason}")]
    Trajectory {
        /// The parameter (`radius`, `period`, ...).
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// A non-finite position or a negative or non-finite time.
    #[error("point {index}: {reason}")]
    BadPoint {
        /// 0-based index in the schedule.
        index: usize,
        /// Why.
        reason: String,
    },
}

/// The desired motion at one instant: `X_d`, `X_d'` and `X_d''` (zero for set points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference<const D: usize = 2> {
    /// `X_d`, m (rad).
    pub x: SVector<f64, D>,
    /// `X_d'`, m/s (rad/s).
    pub xdot: SVector<f64, D>,
    /// `X_d''`, m/s^2 (rad/s^2).
    pub xddot: SVector<f64, D>,
}

impl<const D: usize> Default for Reference<D> {
    fn default() -> Self {
        Self {
            x: SVector::zeros(),
            xdot: SVector::zeros(),
            xddot: SVector::zeros(),
        }
    }
}

/// A platform's orientation along a path: `psi(t) = psi0 + amplitude sin(2 pi t / period)`
/// (rad, rad, s): held when `amplitude` is 0, turning back and forth otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    /// The mean orientation, rad.
    pub psi0: f64,
    /// The swing about it, rad.
    pub amplitude: f64,
    /// The time of one swing, s (> 0).
    pub period: f64,
}

/// A path the task coordinates should follow, with their velocity and acceleration in closed
/// form: a circle or a figure-eight of the end effector (a platform's origin, its orientation
/// following a [`Heading`]), a minimum-jerk move between two points (poses), or a finite
/// Fourier series of every coordinate (an excitation trajectory). Made only by its checked
/// constructors ([`Trajectory::circle`], [`Trajectory::lemniscate`], [`Trajectory::min_jerk`],
/// [`Trajectory::fourier`]), so every one in a program has finite, positive sizes and times.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory<const D: usize = 2> {
    shape: Shape<D>,
    /// The orientation along a planar shape (a platform's third coordinate).
    heading: Option<Heading>,
}

#[derive(Debug, Clone, PartialEq)]
enum Shape<const D: usize> {
    Circle {
        centre: Vector2<f64>,
        radius: f64,
        period: f64,
        phase: f64,
    },
    Lemniscate {
        centre: Vector2<f64>,
        half_width: f64,
        period: f64,
    },
    MinJerk {
        from: SVector<f64, D>,
        to: SVector<f64, D>,
        start: f64,
        duration: f64,
    },
    /// Boxed: its coefficients are most of a target's size.
    Fourier(Box<Fourier<D>>),
}

/// The most harmonics of a [`Trajectory::fourier`].
pub const MAX_HARMONICS: usize = 8;

/// `offset + sum_l (sine_l sin(l w t) + cosine_l cos(l w t))`, `w = 2 pi / period`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Fourier<const D: usize> {
    offset: SVector<f64, D>,
    sine: [SVector<f64, D>; MAX_HARMONICS],
    cosine: [SVector<f64, D>; MAX_HARMONICS],
    harmonics: usize,
    period: f64,
}

impl<const D: usize> Fourier<D> {
    fn at(&self, t: f64) -> Reference<D> {
        let w = std::f64::consts::TAU / self.period;
        let mut r = Reference {
            x: self.offset,
            ..Reference::default()
        };
        for l in 0..self.harmonics {
            let lw = (l + 1) as f64 * w;
            let (s, c) = (lw * t).sin_cos();
            let (a, b) = (self.sine[l], self.cosine[l]);
            r.x += a * s + b * c;
            r.xdot += (a * c - b * s) * lw;
            r.xddot -= (a * s + b * c) * (lw * lw);
        }
        r
    }
}

/// `v` if finite and positive, else the error naming `field` (with its unit).
fn positive(field: &'static str, v: f64, unit: &str) -> Result<f64, TargetError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(TargetError::Trajectory {
            field,
            reason: format!("must be finite and > 0 {unit}, got {v}"),
        })
    }
}

/// `v` if every coordinate is finite, else the error naming `field`.
fn finite_point<const N: usize>(
    field: &'static str,
    v: SVector<f64, N>,
) -> Result<SVector<f64, N>, TargetError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        let values: Vec<String> = v.iter().map(|x| x.to_string()).collect();
        Err(TargetError::Trajectory {
            field,
            reason: format!("must be finite, got ({})", values.join(", ")),
        })
    }
}

/// A planar motion `(p, p', p'')` at one instant.
type Planar = (Vector2<f64>, Vector2<f64>, Vector2<f64>);

impl<const D: usize> Trajectory<D> {
    /// `c + r (cos w, sin w)`, `w = 2 pi t / period + phase`, counter-clockwise: centre (m),
    /// radius (m, > 0), time per turn (s, > 0), angle at t = 0 (rad, finite).
    pub fn circle(
        centre: Vector2<f64>,
        radius: f64,
        period: f64,
        phase: f64,
    ) -> Result<Self, TargetError> {
        if !phase.is_finite() {
            return Err(TargetError::Trajectory {
                field: "phase",
                reason: format!("must be finite rad, got {phase}"),
            });
        }
        let shape = Shape::Circle {
            centre: finite_point("centre", centre)?,
            radius: positive("radius", radius, "m")?,
            period: positive("period", period, "s")?,
            phase,
        };
        Ok(Self {
            shape,
            heading: None,
        })
    }

    /// Gerono's figure-eight `c + (a sin w, a sin w cos w)`, `w = 2 pi t / period`: the
    /// crossing point (m), half width `a` (m, > 0; half height `a / 2`), time per figure (s).
    pub fn lemniscate(
        centre: Vector2<f64>,
        half_width: f64,
        period: f64,
    ) -> Result<Self, TargetError> {
        let shape = Shape::Lemniscate {
            centre: finite_point("centre", centre)?,
            half_width: positive("half_width", half_width, "m")?,
            period: positive("period", period, "s")?,
        };
        Ok(Self {
            shape,
            heading: None,
        })
    }

    /// Minimum-jerk point-to-point motion from `from` to `to` (m, and rad for a platform's
    /// orientation) over `[start, start + duration]` (s; `start >= 0`, `duration > 0`).
    pub fn min_jerk(
        from: SVector<f64, D>,
        to: SVector<f64, D>,
        start: f64,
        duration: f64,
    ) -> Result<Self, TargetError> {
        if !(start.is_finite() && start >= 0.0) {
            return Err(TargetError::Trajectory {
                field: "start",
                reason: format!("must be finite and >= 0 s, got {start}"),
            });
        }
        let shape = Shape::MinJerk {
            from: finite_point("from", from)?,
            to: finite_point("to", to)?,
            start,
            duration: positive("duration", duration, "s")?,
        };
        Ok(Self {
            shape,
            heading: None,
        })
    }

    /// The finite Fourier series `offset + sum_{l=1}^{L} (sine_l sin(l w t) + cosine_l cos(l w
    /// t))`, `w = 2 pi / period`, in every task coordinate (m, and rad for a platform's
    /// orientation): the periodic excitation trajectory of dynamic identification (Swevers,
    /// Ganseman, Tukel, De Schutter and Van Brussel 1997), with `1..=`[`MAX_HARMONICS`]
    /// harmonics, as many sine as cosine coefficients, all finite, and a period > 0 s.
    pub fn fourier(
        offset: SVector<f64, D>,
        sine: &[SVector<f64, D>],
        cosine: &[SVector<f64, D>],
        period: f64,
    ) -> Result<Self, TargetError> {
        let harmonics = sine.len();
        if harmonics == 0 || harmonics > MAX_HARMONICS || cosine.len() != harmonics {
            return Err(TargetError::Trajectory {
                field: "sine",
                reason: format!(
                    "1 to {MAX_HARMONICS} harmonics, as many `sine` as `cosine` rows; got {} \
                     and {}",
                    sine.len(),
                    cosine.len()
                ),
            });
        }
        let mut f = Fourier {
            offset: finite_point("offset", offset)?,
            sine: [SVector::zeros(); MAX_HARMONICS],
            cosine: [SVector::zeros(); MAX_HARMONICS],
            harmonics,
            period: positive("period", period, "s")?,
        };
        for l in 0..harmonics {
            f.sine[l] = finite_point("sine", sine[l])?;
            f.cosine[l] = finite_point("cosine", cosine[l])?;
        }
        Ok(Self {
            shape: Shape::Fourier(Box::new(f)),
            heading: None,
        })
    }

    /// A circle or figure-eight of a platform's origin with its orientation following
    /// `heading` (finite angles, rad; period > 0 s). Only for three task coordinates: a point
    /// robot has no orientation, and a minimum-jerk move carries its own.
    pub fn with_heading(mut self, heading: Heading) -> Result<Self, TargetError> {
        let bad = |field, reason: String| Err(TargetError::Trajectory { field, reason });
        if D != 3 {
            return bad(
                "psi",
                format!("a heading needs 3 task coordinates, this path has {D}"),
            );
        }
        if matches!(self.shape, Shape::MinJerk { .. } | Shape::Fourier(_)) {
            return bad(
                "psi",
                "a minimum-jerk move or a Fourier series holds the orientation in its own \
                 coefficients"
                    .into(),
            );
        }
        if !(heading.psi0.is_finite() && heading.amplitude.is_finite()) {
            return bad("psi", "psi and psi_amplitude must be finite rad".into());
        }
        positive("psi_period", heading.period, "s")?;
        self.heading = Some(heading);
        Ok(self)
    }

    /// The orientation the path holds or turns through, if it has one.
    pub fn heading(&self) -> Option<Heading> {
        self.heading
    }

    /// Position, velocity and acceleration at `t`.
    pub fn reference(&self, t: f64) -> Reference<D> {
        if let Shape::MinJerk {
            from,
            to,
            start,
            duration,
        } = self.shape
        {
            return min_jerk_at(t, (from, to), start, duration);
        }
        if let Shape::Fourier(f) = &self.shape {
            return f.at(t);
        }
        let (p, v, a) = self.planar(t);
        let (hp, hv, ha) = self.heading.map_or((0.0, 0.0, 0.0), |h| heading_at(&h, t));
        let embed = |planar: Vector2<f64>, angular: f64| {
            SVector::from_fn(|i, _| if i < 2 { planar[i] } else { angular })
        };
        Reference {
            x: embed(p, hp),
            xdot: embed(v, hv),
            xddot: embed(a, ha),
        }
    }

    /// A planar shape's position, velocity and acceleration at `t`.
    fn planar(&self, t: f64) -> Planar {
        use std::f64::consts::TAU;
        match self.shape {
            Shape::Circle {
                centre,
                radius,
                period,
                phase,
            } => {
                let w = TAU / period;
                let (s, c) = (w * t + phase).sin_cos();
                (
                    centre + radius * Vector2::new(c, s),
                    radius * w * Vector2::new(-s, c),
                    -radius * w * w * Vector2::new(c, s),
                )
            }
            Shape::Lemniscate {
                centre,
                half_width: a,
                period,
            } => {
                let w = TAU / period;
                let (s, c) = (w * t).sin_cos();
                let (s2, c2) = (2.0 * w * t).sin_cos();
                (
                    centre + a * Vector2::new(s, 0.5 * s2),
                    a * w * Vector2::new(c, c2),
                    -a * w * w * Vector2::new(s, 2.0 * s2),
                )
            }
            Shape::MinJerk { .. } | Shape::Fourier(_) => {
                (Vector2::zeros(), Vector2::zeros(), Vector2::zeros())
            }
        }
    }

    /// How long the path takes to repeat (or to end, for a point-to-point motion), s: a
    /// turning heading's period too when it is longer than the shape's.
    pub fn span(&self) -> f64 {
        let turning = self
            .heading
            .filter(|h| h.amplitude != 0.0)
            .map_or(0.0, |h| h.period);
        match self.shape {
            Shape::Circle { period, .. } | Shape::Lemniscate { period, .. } => period.max(turning),
            Shape::MinJerk {
                start, duration, ..
            } => start + duration,
            Shape::Fourier(ref f) => f.period,
        }
    }
}

/// The minimum-jerk move from `from` to `to` over `[start, start + duration]` at `t`.
fn min_jerk_at<const D: usize>(
    t: f64,
    (from, to): (SVector<f64, D>, SVector<f64, D>),
    start: f64,
    duration: f64,
) -> Reference<D> {
    let u = ((t - start) / duration).clamp(0.0, 1.0);
    let moving = t > start && t < start + duration;
    let p = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    let v = 30.0 * u * u * (1.0 - u) * (1.0 - u) / duration;
    let a = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (duration * duration);
    let d = to - from;
    Reference {
        x: from + p * d,
        xdot: if moving { v * d } else { SVector::zeros() },
        xddot: if moving { a * d } else { SVector::zeros() },
    }
}

/// A heading's angle, rate and acceleration at `t`.
fn heading_at(h: &Heading, t: f64) -> (f64, f64, f64) {
    let w = std::f64::consts::TAU / h.period;
    let (s, c) = (w * t).sin_cos();
    let a = h.amplitude;
    (h.psi0 + a * s, a * w * c, -a * w * w * s)
}

/// Points at which a path is sampled for its checks and for the targets' list.
const PATH_SAMPLES: usize = 200;

/// The desired task coordinates over time: a set point, a schedule of set points, or a path.
/// Never empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Target<const D: usize = 2> {
    points: Vec<(f64, SVector<f64, D>)>,
    path: Option<Trajectory<D>>,
}

impl<const D: usize> Target<D> {
    /// A single static set point.
    pub fn fixed(x: SVector<f64, D>) -> Result<Self, TargetError> {
        Self::schedule(&[TargetPoint { t: 0.0, x }])
    }

    /// A schedule; points are sorted by time and the first applies from `t = 0`. Times are
    /// finite, >= 0 and distinct.
    pub fn schedule(points: &[TargetPoint<D>]) -> Result<Self, TargetError> {
        if points.is_empty() {
            return Err(TargetError::Empty);
        }
        for (index, p) in points.iter().enumerate() {
            let bad = |reason: String| TargetError::BadPoint { index, reason };
            if !(p.t.is_finite() && p.t >= 0.0) {
                return Err(bad(format!("time must be finite and >= 0, got {}", p.t)));
            }
            // Two set points from the same instant: only one of them could ever be the target.
            if let Some(other) = points[..index].iter().position(|q| q.t == p.t) {
                return Err(bad(format!(
                    "at t = {} s, as point {other}: one set point per instant",
                    p.t
                )));
            }
            if !p.x.iter().all(|v| v.is_finite()) {
                let values: Vec<f64> = p.x.iter().copied().collect();
                return Err(bad(format!("position must be finite, got {values:?}")));
            }
        }
        let mut p: Vec<(f64, SVector<f64, D>)> = points.iter().map(|p| (p.t, p.x)).collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Self {
            points: p,
            path: None,
        })
    }

    /// A trajectory; [`Target::points`] then samples one period of it.
    pub fn path(path: Trajectory<D>) -> Self {
        let span = path.span();
        let points = (0..=PATH_SAMPLES)
            .map(|k| {
                let t = span * k as f64 / PATH_SAMPLES as f64;
                (t, path.reference(t).x)
            })
            .collect();
        Self {
            points,
            path: Some(path),
        }
    }

    /// The trajectory, if the target is one.
    pub fn as_path(&self) -> Option<&Trajectory<D>> {
        self.path.as_ref()
    }

    /// `X_d(t)`: on a path its point at `t`; else the last set point whose time has come (the
    /// first one before that).
    pub fn at(&self, t: f64) -> SVector<f64, D> {
        match &self.path {
            Some(p) => p.reference(t).x,
            None => self.points[self.index_at(t)].1,
        }
    }

    /// The reference at `t` (set points: zero derivatives).
    pub fn reference(&self, t: f64) -> Reference<D> {
        match &self.path {
            Some(p) => p.reference(t),
            None => Reference {
                x: self.at(t),
                ..Reference::default()
            },
        }
    }

    /// The set points in time order (at least one); for a path, one period of it sampled
    /// (the points every check before a run goes through).
    pub fn points(&self) -> &[(f64, SVector<f64, D>)] {
        &self.points
    }

    /// The index of the active point at `t` (for a path, the sample at or before `t` within
    /// its period).
    pub fn index_at(&self, t: f64) -> usize {
        self.points
            .iter()
            .rposition(|(ti, _)| *ti <= t)
            .unwrap_or(0)
    }
}
