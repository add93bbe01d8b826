//! What an rt_core capacity error means to a user, and which keys of the config file change it.
//!
//! rt_core sizes its buffers at construction and refuses a larger input with `Capacity { what,
//! got, capacity }`, naming the buffer by its own structure (`ICP index cells
//! (icp.index_max_cells)`): true, and nothing a user can act on — the cap is not in the file, and
//! what overflows it is seldom a cap too small but an input that is not what the stage expects.
//! Here each such buffer gets what it likely means and the file's keys that change it, named as
//! the file spells them (through [`crate::config_keys`]).

use crate::config_keys::{as_written, file_key};
use rt_core::Error;

/// One buffer's explanation.
struct Hint {
    /// The buffer, as rt_core's `Capacity::what` names it.
    what: &'static str,
    /// What an overflow likely means.
    means: &'static str,
    /// Keys (rt_core's or the file's names) and what to do with each.
    keys: &'static [(&'static str, &'static str)],
}

/// The explained buffers.
const HINTS: &[Hint] = &[Hint {
    what: "ICP index cells (icp.index_max_cells)",
    means: "the model cloud spans more than a back (a back needs under a million cells of the \
            default 5 mm): the first frame's mask holds more than the back, a wall or the floor \
            that the segmentation took for it or that the depth range let in",
    keys: &[
        ("mask.max_depth_m", "nearer than the room behind the person"),
        ("mask.roi", "around the person"),
        ("icp.index_cell_m", "larger (fewer, coarser cells; the tracking gets coarser too)"),
    ],
}];

/// `e`'s message, followed for a known capacity error by what it likely means and which keys
/// of the file change it.
pub fn explained(e: &Error) -> String {
    let Error::Capacity { what, .. } = e else { return e.to_string() };
    let Some(h) = HINTS.iter().find(|h| h.what == *what) else { return e.to_string() };
    let keys: Vec<String> =
        h.keys.iter().map(|(k, act)| format!("{} {act}", as_written(file_key(k)))).collect();
    format!("{e}: {}. Set {}", h.means, keys.join(", or "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rt_core::Point;
    use rt_core::nn_index::{IndexConfig, ModelIndex};

    #[test]
    fn the_index_overflow_says_what_it_means_and_which_file_keys_change_it() {
        // A wall 3 x 2 m at 1.6 m, slightly oblique: the error rt_core really gives (its `what`
        // is what finds the hint).
        let at = |i: usize| ((i % 30) as f64 * 0.1, (i / 30) as f64 * 0.1);
        let wall: Vec<Point> = (0..600).map(at).map(|(x, y)| Point::new(x, y, 1.6 + 0.05 * x)).collect();
        let e = ModelIndex::build(&IndexConfig::default(), &wall).unwrap_err();
        let text = explained(&e);
        assert!(text.starts_with("input ICP index cells (icp.index_max_cells) has "), "{text}");
        for want in ["spans more than a back", "[mask] max_depth_m", "[mask] roi", "[tracker] index_cell_m"] {
            assert!(text.contains(want), "lacks {want:?}: {text}");
        }
        let other = Error::Capacity { what: "contact poses", got: 2, capacity: 1 };
        assert_eq!(explained(&other), other.to_string(), "others unchanged");
    }
}
