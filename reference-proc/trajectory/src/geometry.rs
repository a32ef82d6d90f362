//! Paths parameterised by arc length s: position, unit tangent and signed curvature.
//!
//! Keeping geometry (where) apart from the speed profile (when) makes every trajectory
//! C2 in time as soon as its path has continuous curvature: P'(s) is the unit tangent,
//! P''(s) = kappa(s) n(s), and the time derivatives follow by the chain rule.

use crate::quadrature::{cumulative, gauss_legendre};
use crate::ReferenceError;

/// One point of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// NED position, m.
    pub position: [f64; 2],
    /// Course chi of the tangent, rad, continuous along the path (not wrapped).
    pub course: f64,
    /// Signed curvature d chi / ds, 1/m (positive turning to starboard).
    pub curvature: f64,
}

impl PathPoint {
    /// Unit tangent dP/ds.
    pub fn tangent(&self) -> [f64; 2] {
        [self.course.cos(), self.course.sin()]
    }

    /// Unit normal to starboard of the tangent.
    pub fn normal(&self) -> [f64; 2] {
        [-self.course.sin(), self.course.cos()]
    }
}

/// A path by arc length.
pub trait PathGeometry: Send + Sync {
    fn at(&self, s: f64) -> PathPoint;
    /// Length of a finite path, m; `None` for one that goes on for ever.
    fn length(&self) -> Option<f64>;
}

/// Straight line from `start` with a constant course.
#[derive(Debug, Clone, Copy)]
pub struct Line {
    pub start: [f64; 2],
    pub course: f64,
}

impl PathGeometry for Line {
    fn at(&self, s: f64) -> PathPoint {
        PathPoint {
            position: [
                self.start[0] + s * self.course.cos(),
                self.start[1] + s * self.course.sin(),
            ],
            course: self.course,
            curvature: 0.0,
        }
    }

    fn length(&self) -> Option<f64> {
        None
    }
}

/// Circle through the origin, starting with course north; `turn` = +1 to starboard.
#[derive(Debug, Clone, Copy)]
pub struct Circle {
    pub radius: f64,
    pub turn: f64,
}

impl PathGeometry for Circle {
    fn at(&self, s: f64) -> PathPoint {
        let course = self.turn * s / self.radius;
        // Centre at (0, turn R): the circle passes the origin heading north.
        PathPoint {
            position: [
                self.radius * course.sin() * self.turn,
                self.turn * self.radius * (1.0 - course.cos()),
            ],
            course,
            curvature: self.turn / self.radius,
        }
    }

    fn length(&self) -> Option<f64> {
        None
    }
}

/// y = A sin(2 pi x / lambda), x north, run at constant speed along the curve.
/// The arc length has no closed form (an elliptic integral), so it is tabulated once
/// per wavelength and inverted by Newton's method.
#[derive(Debug, Clone)]
pub struct Sine {
    amplitude: f64,
    wavenumber: f64,
    wavelength: f64,
    panel: f64,
    /// Arc length from x = 0 to each panel edge of one wavelength.
    arc_table: Vec<f64>,
}

const SINE_PANELS: usize = 256;

impl Sine {
    pub fn new(amplitude: f64, wavelength: f64) -> Self {
        let wavenumber = 2.0 * std::f64::consts::PI / wavelength;
        let panel = wavelength / SINE_PANELS as f64;
        let g = |x: f64| {
            [
                (1.0 + (amplitude * wavenumber * (wavenumber * x).cos()).powi(2)).sqrt(),
                0.0,
            ]
        };
        let arc_table = cumulative(&g, 0.0, panel, SINE_PANELS)
            .into_iter()
            .map(|v| v[0])
            .collect();
        Self {
            amplitude,
            wavenumber,
            wavelength,
            panel,
            arc_table,
        }
    }

    fn slope(&self, x: f64) -> f64 {
        self.amplitude * self.wavenumber * (self.wavenumber * x).cos()
    }

    fn arc_length_to(&self, x: f64) -> f64 {
        let per_wave = self.arc_table[SINE_PANELS];
        let waves = (x / self.wavelength).floor();
        let rest = x - waves * self.wavelength;
        let i = ((rest / self.panel) as usize).min(SINE_PANELS - 1);
        let lo = i as f64 * self.panel;
        let g = |x: f64| [(1.0 + self.slope(x).powi(2)).sqrt(), 0.0];
        waves * per_wave + self.arc_table[i] + gauss_legendre(g, lo, rest)[0]
    }

    /// x at arc length s.
    fn x_at(&self, s: f64) -> f64 {
        let per_wave = self.arc_table[SINE_PANELS];
        let mut x = s * self.wavelength / per_wave;
        for _ in 0..30 {
            let step = (self.arc_length_to(x) - s) / (1.0 + self.slope(x).powi(2)).sqrt();
            x -= step;
            if step.abs() < 1e-14 * (1.0 + x.abs()) {
                break;
            }
        }
        x
    }
}

impl PathGeometry for Sine {
    fn at(&self, s: f64) -> PathPoint {
        let x = self.x_at(s);
        let k = self.wavenumber;
        let slope = self.slope(x);
        let second = -self.amplitude * k * k * (k * x).sin();
        PathPoint {
            position: [x, self.amplitude * (k * x).sin()],
            course: slope.atan(),
            curvature: second / (1.0 + slope * slope).powf(1.5),
        }
    }

    fn length(&self) -> Option<f64> {
        None
    }
}

/// Polyline through waypoints whose corners are replaced by curvature-continuous blends.
///
/// A blend turns the course by the corner's angle with curvature
/// kappa(sigma) = (dchi / L) h'(sigma / L), h the quintic smoothstep, so curvature rises
/// from zero and returns to zero: position, tangent and curvature are continuous at both
/// ends, which makes the trajectory C2 in time. `corner_radius` R places the blend where a
/// circular fillet of radius R would sit: it leaves and rejoins the legs at the fillet's
/// tangent points, R tan(|dchi|/2) from the waypoint. A curvature-continuous blend in the
/// same room must turn tighter mid-corner than the fillet; [`WaypointPath::min_turn_radius`]
/// reports how tight (0.58 R for a right angle).
/// Past the last waypoint the path continues along the last leg.
#[derive(Debug, Clone)]
pub struct WaypointPath {
    pieces: Vec<Piece>,
    length: f64,
}

#[derive(Debug, Clone)]
struct Piece {
    /// Arc length where the piece starts.
    s0: f64,
    length: f64,
    start: [f64; 2],
    course_in: f64,
    kind: PieceKind,
}

#[derive(Debug, Clone)]
enum PieceKind {
    Straight,
    Blend {
        turn: f64,
        /// Displacement from the blend's start at each panel edge.
        table: Vec<[f64; 2]>,
        panel: f64,
    },
}

const BLEND_PANELS: usize = 64;
/// Peak of h'(tau) = 30 tau^2 (1 - tau)^2, at tau = 1/2.
const SMOOTHSTEP_PEAK_SLOPE: f64 = 1.875;

fn smoothstep(t: f64) -> f64 {
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

fn smoothstep_slope(t: f64) -> f64 {
    30.0 * t * t * (1.0 - t) * (1.0 - t)
}

impl Piece {
    fn at(&self, s: f64) -> PathPoint {
        let sigma = s - self.s0;
        match &self.kind {
            PieceKind::Straight => {
                let (sn, cs) = self.course_in.sin_cos();
                PathPoint {
                    position: [self.start[0] + sigma * cs, self.start[1] + sigma * sn],
                    course: self.course_in,
                    curvature: 0.0,
                }
            }
            PieceKind::Blend { turn, table, panel } => {
                let sigma = sigma.clamp(0.0, self.length);
                let course_at = |q: f64| self.course_in + turn * smoothstep(q / self.length);
                let i = ((sigma / panel) as usize).min(BLEND_PANELS - 1);
                let f = |q: f64| {
                    let c = course_at(q);
                    [c.cos(), c.sin()]
                };
                let part = gauss_legendre(f, i as f64 * panel, sigma);
                PathPoint {
                    position: [
                        self.start[0] + table[i][0] + part[0],
                        self.start[1] + table[i][1] + part[1],
                    ],
                    course: course_at(sigma),
                    curvature: turn / self.length * smoothstep_slope(sigma / self.length),
                }
            }
        }
    }
}

impl WaypointPath {
    pub fn new(waypoints: &[[f64; 2]], corner_radius: f64) -> Result<Self, ReferenceError> {
        use ReferenceError::BadPath;
        if waypoints.len() < 2 {
            return Err(BadPath(format!(
                "a path needs at least two waypoints, got {}",
                waypoints.len()
            )));
        }
        if !(corner_radius.is_finite() && corner_radius > 0.0) {
            return Err(BadPath(format!(
                "corner_radius must be a positive number of metres, got {corner_radius}"
            )));
        }
        if let Some(i) = waypoints
            .iter()
            .position(|w| !(w[0].is_finite() && w[1].is_finite()))
        {
            return Err(BadPath(format!("waypoint {i} is not finite")));
        }
        let far = |w: &[f64; 2]| w[0].abs().max(w[1].abs()) > crate::MAX_EXTENT_M;
        if let Some(i) = waypoints.iter().position(far) {
            return Err(BadPath(format!(
                "waypoint {i} is more than {} m from the origin",
                crate::MAX_EXTENT_M
            )));
        }
        if corner_radius > crate::MAX_EXTENT_M {
            return Err(BadPath(format!(
                "corner_radius must be at most {} m, got {corner_radius}",
                crate::MAX_EXTENT_M
            )));
        }
        let legs: Vec<([f64; 2], f64, f64)> = waypoints
            .windows(2)
            .map(|w| {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
                (w[0], d[1].atan2(d[0]), d[0].hypot(d[1]))
            })
            .collect();
        if let Some(i) = legs.iter().position(|l| l.2 < 1e-9) {
            return Err(BadPath(format!("waypoints {i} and {} coincide", i + 1)));
        }
        // Turn at each inner waypoint, wrapped to (-pi, pi], and the blend it needs.
        struct Corner {
            turn: f64,
            length: f64,
            tangent_length: f64,
            table: Vec<[f64; 2]>,
        }
        let mut corners = Vec::new();
        for (i, pair) in legs.windows(2).enumerate() {
            let mut turn = pair[1].1 - pair[0].1;
            turn = (turn + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            if turn.abs() > 179.0_f64.to_radians() {
                return Err(BadPath(format!(
                    "the path reverses at waypoint {}: a turn of {:.1} deg cannot be rounded",
                    i + 1,
                    turn.to_degrees()
                )));
            }
            let tangent_length = corner_radius * (0.5 * turn.abs()).tan();
            // The blend of unit length, then scaled so its tangent points match the fillet's.
            let unit = |q: f64| {
                let c = turn * smoothstep(q);
                [c.cos(), c.sin()]
            };
            let unit_chord = {
                let end =
                    cumulative(&unit, 0.0, 1.0 / BLEND_PANELS as f64, BLEND_PANELS)[BLEND_PANELS];
                end[0].hypot(end[1])
            };
            let length = if turn == 0.0 {
                0.0
            } else {
                tangent_length * 2.0 * (0.5 * turn).cos() / unit_chord
            };
            let table = if length > 0.0 {
                let f = |q: f64| unit(q / length);
                cumulative(&f, 0.0, length / BLEND_PANELS as f64, BLEND_PANELS)
            } else {
                vec![[0.0, 0.0]; BLEND_PANELS + 1]
            };
            corners.push(Corner {
                turn,
                length,
                tangent_length,
                table,
            });
        }
        // Each leg must hold the tangent lengths of the corners at both its ends.
        for (j, leg) in legs.iter().enumerate() {
            let before = if j > 0 {
                corners[j - 1].tangent_length
            } else {
                0.0
            };
            let after = corners.get(j).map_or(0.0, |c| c.tangent_length);
            if before + after > leg.2 + 1e-9 {
                return Err(BadPath(format!(
                    "leg {j} ({:.2} m, waypoints {j} to {}) is too short to round its corners with corner_radius {corner_radius} m: they need {:.2} m",
                    leg.2,
                    j + 1,
                    before + after
                )));
            }
        }
        let mut pieces = Vec::new();
        let mut s = 0.0;
        let mut course_offset = 0.0; // keeps the course continuous across wraps
        for (j, leg) in legs.iter().enumerate() {
            let before = if j > 0 {
                corners[j - 1].tangent_length
            } else {
                0.0
            };
            let after = corners.get(j).map_or(0.0, |c| c.tangent_length);
            let course = leg.1 + course_offset;
            let (sn, cs) = leg.1.sin_cos();
            let start = [leg.0[0] + before * cs, leg.0[1] + before * sn];
            let straight = leg.2 - before - after;
            pieces.push(Piece {
                s0: s,
                length: straight,
                start,
                course_in: course,
                kind: PieceKind::Straight,
            });
            s += straight;
            if let Some(c) = corners.get(j) {
                let blend_start = [start[0] + straight * cs, start[1] + straight * sn];
                let rotate = |d: [f64; 2]| [cs * d[0] - sn * d[1], sn * d[0] + cs * d[1]];
                let table = c.table.iter().map(|&d| rotate(d)).collect();
                pieces.push(Piece {
                    s0: s,
                    length: c.length,
                    start: blend_start,
                    course_in: course,
                    kind: PieceKind::Blend {
                        turn: c.turn,
                        table,
                        panel: c.length / BLEND_PANELS as f64,
                    },
                });
                s += c.length;
                course_offset += c.turn - (legs[j + 1].1 - leg.1);
            }
        }
        Ok(Self { pieces, length: s })
    }

    /// Smallest radius of curvature anywhere on the path, m (infinite for a polyline
    /// without corners): peak blend curvature 1.875 |dchi| / L.
    pub fn min_turn_radius(&self) -> f64 {
        self.pieces
            .iter()
            .filter_map(|p| match p.kind {
                PieceKind::Blend { turn, .. } => {
                    Some(p.length / (SMOOTHSTEP_PEAK_SLOPE * turn.abs()))
                }
                PieceKind::Straight => None,
            })
            .fold(f64::INFINITY, f64::min)
    }
}

impl PathGeometry for WaypointPath {
    fn at(&self, s: f64) -> PathPoint {
        let s = s.max(0.0);
        let i = self.pieces.partition_point(|p| p.s0 <= s).saturating_sub(1);
        // The last piece is a straight leg; past its end it extends the path.
        self.pieces[i].at(s)
    }

    fn length(&self) -> Option<f64> {
        Some(self.length)
    }
}
