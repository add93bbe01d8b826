//! Choice of the stroke's start S (upper back) and goal G (lower back) on the mesh.
//!
//! Default rule: take the largest connected component of the mesh (a stray island of a few
//! triangles must not capture an end), its extent along the camera's vertical axis (image y,
//! pointing down) and its horizontal centre (the median x of its vertices, robust to an arm or a
//! ragged edge on one side). S is the component vertex nearest, in the image plane (x, y), to
//! the point on that centre line `start_fraction` of the height below the top; G the one
//! nearest to `goal_fraction` above the bottom. Alternatively S and G are given as 3-D points
//! and snap to the nearest vertex that has an edge; if they then lie in different components,
//! the path search reports `Error::Disconnected`.

use crate::error::{Error, check_range};
use crate::graph::{Components, MeshGraph};
use crate::{Point, Real};

/// How S and G are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StrokeEnds {
    /// On the back's vertical centre line, at fractions of its height.
    CentreLine {
        /// Distance of S below the top, as a fraction of the back's height.
        start_fraction: Real,
        /// Distance of G above the bottom, as a fraction of the back's height.
        goal_fraction: Real,
    },
    /// Explicit points in the camera frame (m).
    Points {
        /// Where the stroke starts.
        start: Point,
        /// Where it ends.
        goal: Point,
    },
}

impl Default for StrokeEnds {
    fn default() -> Self {
        Self::CentreLine { start_fraction: 0.15, goal_fraction: 0.15 }
    }
}

impl StrokeEnds {
    /// Checks the fractions (each in 0..0.5, S above G) or the points' finiteness.
    pub fn validate(&self) -> Result<(), Error> {
        match *self {
            Self::CentreLine { start_fraction, goal_fraction } => {
                check_range("model.stroke.start_fraction", start_fraction, 0.0, 0.49, "0..=0.49")?;
                check_range("model.stroke.goal_fraction", goal_fraction, 0.0, 0.49, "0..=0.49")
            }
            Self::Points { start, goal } => {
                if !(crate::cloud::is_finite(&start) && crate::cloud::is_finite(&goal)) {
                    return Err(Error::NonFinite { what: "model.stroke start/goal point" });
                }
                Ok(())
            }
        }
    }
}

/// Chooses S and G. `scratch` holds the component labels; `xs` is a buffer of node capacity
/// for the median. Returns (S, G) vertex ids.
pub fn choose_ends(
    rule: &StrokeEnds,
    vertices: &[Point],
    g: &MeshGraph,
    scratch: &mut Components,
    xs: &mut Vec<Real>,
) -> Result<(u32, u32), Error> {
    rule.validate()?;
    match *rule {
        StrokeEnds::Points { start, goal } => {
            let s = nearest_connected(vertices, g, &start).ok_or(Error::Empty { what: "mesh edges" })?;
            let e = nearest_connected(vertices, g, &goal).ok_or(Error::Empty { what: "mesh edges" })?;
            Ok((s, e))
        }
        StrokeEnds::CentreLine { start_fraction, goal_fraction } => {
            let big = scratch.label(g).ok_or(Error::Empty { what: "mesh edges" })?;
            let members = |i: usize| scratch.label[i] == big;
            xs.clear();
            let (mut top, mut bottom) = (Real::INFINITY, Real::NEG_INFINITY);
            for (i, p) in vertices.iter().enumerate() {
                if members(i) && xs.len() < xs.capacity() {
                    xs.push(p.x);
                    top = top.min(p.y);
                    bottom = bottom.max(p.y);
                }
            }
            let mid = xs.len() / 2;
            let (_, &mut xc, _) = xs.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
            let h = bottom - top;
            let s_target = Point::new(xc, top + start_fraction * h, 0.0);
            let g_target = Point::new(xc, bottom - goal_fraction * h, 0.0);
            let s =
                nearest_in_image(vertices, &s_target, members).ok_or(Error::Empty { what: "component" })?;
            let e =
                nearest_in_image(vertices, &g_target, members).ok_or(Error::Empty { what: "component" })?;
            Ok((s, e))
        }
    }
}

/// The vertex with at least one edge nearest to `q` in 3-D.
fn nearest_connected(vertices: &[Point], g: &MeshGraph, q: &Point) -> Option<u32> {
    (0..vertices.len() as u32).filter(|&i| g.degree(i) > 0).min_by(|&a, &b| {
        (vertices[a as usize] - q).norm_squared().total_cmp(&(vertices[b as usize] - q).norm_squared())
    })
}

/// The member vertex nearest to `q` in the image plane (x, y).
fn nearest_in_image(vertices: &[Point], q: &Point, member: impl Fn(usize) -> bool) -> Option<u32> {
    let d2 = |p: &Point| (p.x - q.x).powi(2) + (p.y - q.y).powi(2);
    (0..vertices.len())
        .filter(|&i| member(i))
        .min_by(|&a, &b| d2(&vertices[a]).total_cmp(&d2(&vertices[b])))
        .map(|i| i as u32)
}
