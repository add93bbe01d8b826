//! Optional tracker terms that switched themselves off at start-up, and why ("degrade, never
//! refuse", issue 25).
//!
//! A model frame without the data one optional term needs (no edge of the back against the
//! room, no texture, too few points for the bands) costs that term, not the start: the tracker
//! records a [`DegradedTerm`] and tracks with what remains; the interlock judges that tracking
//! with its usual gates. Required parts (the ICP, a non-empty model) still fail with an error.
//!
//! Codes are part of the interface (the daemon's summary and telemetry carry them): never
//! renumber, only append.

use core::fmt;

/// An optional term of the tracker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Term {
    /// The bands' outline term ([`crate::boundary`]): pins a band's turn and slide in its plane.
    Outline,
    /// The bands' photometric term ([`crate::segmented::photometric`]): pins the skin's slide.
    Photometric,
    /// The piecewise-rigid bands along the spine ([`crate::segmented`]); their outline and
    /// photometric terms go with them (then only this entry is recorded).
    Bands,
    /// The visibility-aware fitness ([`crate::visibility`]); without it the daemon's samples
    /// carry Eq. (2) in its place, as with `visibility = false`.
    Visibility,
}

impl Term {
    /// Stable numeric code.
    pub fn code(self) -> u16 {
        match self {
            Term::Outline => 1,
            Term::Photometric => 2,
            Term::Bands => 3,
            Term::Visibility => 4,
        }
    }

    /// Stable name (snake case, as in the summary and telemetry).
    pub fn name(self) -> &'static str {
        match self {
            Term::Outline => "outline",
            Term::Photometric => "photometric",
            Term::Bands => "bands",
            Term::Visibility => "visibility",
        }
    }
}

/// Why a term was switched off.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// The model frame shows no labelled edge of the back against something behind it (no
    /// part labels, or no valid depth beyond the back: nothing of the room behind it).
    NoOutline,
    /// No model point sees a brightness gradient in the model frame's colour (a plain gown).
    NoTexture,
    /// The model frame came without a colour image aligned to depth.
    NoColour,
    /// Fewer than two bands hold `segmented.min_points` of the model's points: a band with
    /// fewer is never fitted, and with one fitted band all take its transform (no bending).
    TooFewPoints,
    /// The model spans less than [`crate::segmented::bands::MIN_EXTENT_M`] along the spine:
    /// there are no bands to lay.
    ShortAlongSpine,
    /// The tracker was built for clouds only (no intrinsics): there is no frame to take an
    /// outline, a colour or a visibility from.
    CloudsOnly,
}

impl Reason {
    /// Stable numeric code.
    pub fn code(self) -> u16 {
        match self {
            Reason::NoOutline => 1,
            Reason::NoTexture => 2,
            Reason::NoColour => 3,
            Reason::TooFewPoints => 4,
            Reason::ShortAlongSpine => 5,
            Reason::CloudsOnly => 6,
        }
    }

    /// Stable name (snake case, as in the summary and telemetry).
    pub fn name(self) -> &'static str {
        match self {
            Reason::NoOutline => "no_outline",
            Reason::NoTexture => "no_texture",
            Reason::NoColour => "no_colour",
            Reason::TooFewPoints => "too_few_points",
            Reason::ShortAlongSpine => "short_along_spine",
            Reason::CloudsOnly => "clouds_only",
        }
    }

    /// The reason in words, for the log.
    pub fn describe(self) -> &'static str {
        match self {
            Reason::NoOutline => {
                "the model frame shows no labelled edge of the back against the room behind it"
            }
            Reason::NoTexture => "no model point sees any texture in the model frame's colour image",
            Reason::NoColour => "the model frame has no colour image aligned to depth",
            Reason::TooFewPoints => "fewer than two bands hold segmented.min_points model points",
            Reason::ShortAlongSpine => "the model spans less than 1 mm along the spine",
            Reason::CloudsOnly => "the tracker was built for clouds only",
        }
    }
}

/// One term switched off and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DegradedTerm {
    /// Which term.
    pub term: Term,
    /// Why.
    pub reason: Reason,
}

impl fmt::Display for DegradedTerm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the {} term is off ({}: {})", self.term.name(), self.reason.name(), self.reason.describe())
    }
}

/// At most one entry per [`Term`].
pub const MAX_DEGRADED: usize = 4;

/// The terms a tracker switched off, in the order it did (fixed capacity: no allocation).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DegradedTerms(heapless::Vec<DegradedTerm, MAX_DEGRADED>);

impl DegradedTerms {
    /// Records that `term` is off for `reason`; a term already recorded keeps its first reason.
    pub fn record(&mut self, term: Term, reason: Reason) {
        if !self.contains(term) {
            // One entry per term and MAX_DEGRADED terms: never full.
            let _ = self.0.push(DegradedTerm { term, reason });
        }
    }

    /// Whether `term` was switched off.
    pub fn contains(&self, term: Term) -> bool {
        self.0.iter().any(|d| d.term == term)
    }

    /// The entries.
    pub fn as_slice(&self) -> &[DegradedTerm] {
        &self.0
    }

    /// Whether every term is on.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_term_is_recorded_once_with_its_first_reason_and_codes_are_distinct() {
        let mut d = DegradedTerms::default();
        assert!(d.is_empty());
        d.record(Term::Outline, Reason::NoOutline);
        d.record(Term::Outline, Reason::CloudsOnly);
        d.record(Term::Photometric, Reason::NoColour);
        assert_eq!(
            d.as_slice(),
            &[
                DegradedTerm { term: Term::Outline, reason: Reason::NoOutline },
                DegradedTerm { term: Term::Photometric, reason: Reason::NoColour }
            ]
        );
        for t in [Term::Outline, Term::Photometric, Term::Bands, Term::Visibility] {
            d.record(t, Reason::CloudsOnly);
        }
        assert_eq!(d.as_slice().len(), MAX_DEGRADED);
        let terms = [Term::Outline, Term::Photometric, Term::Bands, Term::Visibility];
        let codes: std::collections::BTreeSet<u16> = terms.iter().map(|t| t.code()).collect();
        assert_eq!(codes.len(), terms.len());
        let reasons = [
            Reason::NoOutline,
            Reason::NoTexture,
            Reason::NoColour,
            Reason::TooFewPoints,
            Reason::ShortAlongSpine,
            Reason::CloudsOnly,
        ];
        let codes: std::collections::BTreeSet<u16> = reasons.iter().map(|r| r.code()).collect();
        assert_eq!(codes.len(), reasons.len());
        let shown = DegradedTerm { term: Term::Outline, reason: Reason::NoOutline }.to_string();
        assert!(shown.contains("outline term is off (no_outline"), "{shown}");
    }
}
