//! Verdicts on a claim about a method against GAIL, from a [`Comparison`]
//! by the rule of [`RULE`] (which the report prints as it is).

use std::fmt;

use serde::Serialize;

use super::compare::Comparison;

/// What the paper claims of a method against GAIL in a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Claim {
    /// "The method scores higher than GAIL."
    Greater,
    /// "The method scores no differently from GAIL" (within the margin).
    Equivalent,
}

/// The three verdicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum VerdictKind {
    /// The runs support the claim.
    Reproduced,
    /// They neither support nor contradict it.
    NotReproduced,
    /// They support the opposite.
    Contradicted,
}

/// Why: the figure that decided.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Reason {
    /// `q < α` and the interval of `Δ` above 0.
    Better,
    /// `q < α` and the interval of `Δ` below 0.
    Worse,
    /// `q < α` and the interval of `Δ` excludes 0.
    Different,
    /// TOST p below α: `|Δ|` within the margin.
    Equivalent {
        /// TOST p.
        p: f64,
    },
    /// The exact test cannot give a p below α with these seeds.
    CannotReject {
        /// Its smallest attainable p.
        min_p: f64,
    },
    /// The seeds' minimum detectable effect exceeds the effect in question
    /// (`|Δ|` for "greater", the margin for "equivalent").
    Underpowered {
        /// MDE.
        mde: f64,
        /// The effect it is compared with.
        effect: f64,
        /// Whether `effect` is the margin (else `|Δ|`).
        margin: bool,
    },
    /// Fewer than 2 runs on a side: no interval, no power.
    TooFewRuns,
    /// No expert/random reference, hence no margin.
    NoMargin,
    /// Nothing decisive: the q (greater) or TOST p (equivalent).
    Inconclusive {
        /// Which p.
        p: f64,
        /// Whether it is a TOST p (else q).
        tost: bool,
    },
}

/// A verdict and its reason.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Verdict {
    /// The verdict.
    pub kind: VerdictKind,
    /// Why.
    pub reason: Reason,
}

/// The rule, as the report prints it.
pub const RULE: &str = "With α = 0.05, q the Benjamini–Hochberg q of the permutation test over the table's tests, \
Δ = method − GAIL with its 95 % bootstrap interval, the TOST margin δ = ±10 % of the expert − random span and \
MDE the smallest difference the seeds detect with 80 % power:\n\n\
- **\"better than GAIL\"**: *reproduced* if q < α and the interval of Δ lies above 0; *contradicted* if q < α and \
it lies below 0, or if TOST shows |Δ| < δ (no improvement worth the name); otherwise *not reproduced*, \
*underpowered* when the exact test cannot reach p < α with these seeds or MDE > |Δ|.\n\
- **\"no different from GAIL\"**: *reproduced* if TOST p < α; *contradicted* if q < α and the interval of Δ \
excludes 0; otherwise *not reproduced*, *underpowered* when MDE > δ (the seeds cannot resolve a difference \
as small as the margin).";

/// The verdict on `claim` by [`RULE`], at the comparison's α.
pub fn verdict(c: &Comparison, claim: Claim) -> Verdict {
    use Reason::*;
    use VerdictKind::*;
    let a = c.alpha;
    let significant = c.q_or_p().is_some_and(|q| q < a);
    let tost_p = c.tost.map(|t| t.p);
    let equivalent = tost_p.filter(|&p| p < a);
    let v = |kind, reason| Verdict { kind, reason };
    let Some((lo, hi)) = c.diff_ci else { return v(NotReproduced, TooFewRuns) };
    match claim {
        Claim::Greater => {
            if significant && lo > 0.0 {
                v(Reproduced, Better)
            } else if significant && hi < 0.0 {
                v(Contradicted, Worse)
            } else if let Some(p) = equivalent {
                v(Contradicted, Equivalent { p })
            } else if c.min_p >= a {
                v(NotReproduced, CannotReject { min_p: c.min_p })
            } else if let Some(mde) = c.mde.filter(|&m| m > c.diff.abs()) {
                v(NotReproduced, Underpowered { mde, effect: c.diff.abs(), margin: false })
            } else {
                v(NotReproduced, Inconclusive { p: c.q_or_p().unwrap_or(1.0), tost: false })
            }
        }
        Claim::Equivalent => {
            if let Some(p) = equivalent {
                v(Reproduced, Equivalent { p })
            } else if significant && (lo > 0.0 || hi < 0.0) {
                v(Contradicted, Different)
            } else if let Some(t) = c.tost {
                match c.mde.filter(|&m| m > t.margin) {
                    Some(mde) => v(NotReproduced, Underpowered { mde, effect: t.margin, margin: true }),
                    None => v(NotReproduced, Inconclusive { p: t.p, tost: true }),
                }
            } else {
                v(NotReproduced, NoMargin)
            }
        }
    }
}

impl fmt::Display for Verdict {
    /// `reproduced`, `contradicted (worse)`, `not reproduced (underpowered:
    /// MDE 412.3 > |Δ| 55.1)`, ….
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = match self.kind {
            VerdictKind::Reproduced => "reproduced",
            VerdictKind::NotReproduced => "not reproduced",
            VerdictKind::Contradicted => "contradicted",
        };
        match self.reason {
            Reason::Better => write!(f, "{kind}"),
            Reason::Equivalent { .. } if self.kind == VerdictKind::Reproduced => write!(f, "{kind}"),
            Reason::Worse => write!(f, "{kind} (worse)"),
            Reason::Different => write!(f, "{kind} (different)"),
            Reason::Equivalent { p } if p < 0.001 => write!(f, "{kind} (equivalent, TOST p < 0.001)"),
            Reason::Equivalent { p } => write!(f, "{kind} (equivalent, TOST p = {p:.3})"),
            Reason::CannotReject { min_p } => write!(f, "{kind} (underpowered: smallest attainable p {min_p:.2})"),
            Reason::Underpowered { mde, effect, margin } => {
                write!(f, "{kind} (underpowered: MDE {mde:.1} > {} {effect:.1})", if margin { "δ" } else { "|Δ|" })
            }
            Reason::TooFewRuns => write!(f, "{kind} (fewer than 2 runs)"),
            Reason::NoMargin => write!(f, "{kind} (no expert/random reference)"),
            Reason::Inconclusive { p, tost } => write!(f, "{kind} ({} = {p:.3})", if tost { "TOST p" } else { "q" }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::compare::{CompareConfig, compare};
    use super::*;

    fn cmp(x: &[f64], y: &[f64], span: Option<f64>) -> Comparison {
        compare(x, y, span, &CompareConfig::default()).unwrap()
    }

    #[test]
    fn better_claim() {
        let gail = [100.0, 102.0, 98.0, 101.0, 99.0];
        // Complete separation: p = 2/252, interval above 0 (no margin: no TOST).
        let c = cmp(&[150.0, 152.0, 148.0, 151.0, 149.0], &gail, None);
        assert_eq!(verdict(&c, Claim::Greater), Verdict { kind: VerdictKind::Reproduced, reason: Reason::Better });
        // The same, but q (over a family) 0.3: not reproduced, and since
        // MDE < |Δ| = 50, not for want of power.
        let mut c2 = c.clone();
        c2.q = Some(0.3);
        let v = verdict(&c2, Claim::Greater);
        assert_eq!(v.kind, VerdictKind::NotReproduced);
        assert_eq!(v.to_string(), "not reproduced (q = 0.300)");
        // Worse.
        let c = cmp(&[50.0, 52.0, 48.0, 51.0, 49.0], &gail, None);
        assert_eq!(verdict(&c, Claim::Greater).to_string(), "contradicted (worse)");
        // 3 seeds against 3: the exact test's smallest p is 0.1.
        let c = cmp(&[150.0, 152.0, 148.0], &[100.0, 102.0, 98.0], None);
        assert_eq!(verdict(&c, Claim::Greater).to_string(), "not reproduced (underpowered: smallest attainable p 0.10)");
        // Noisy seeds, a small difference: the MDE is far above |Δ|.
        let c = cmp(&[100.0, 300.0, 50.0, 250.0, 160.0], &[90.0, 310.0, 40.0, 240.0, 150.0], None);
        let v = verdict(&c, Claim::Greater);
        assert!(matches!(v.reason, Reason::Underpowered { margin: false, .. }), "{v}");
    }

    #[test]
    fn equivalence_claim() {
        let gail = [100.0, 102.0, 98.0, 101.0, 99.0];
        // Span 1000, δ = 100; Δ = 1 with tiny spread: equivalent; and that
        // contradicts "better".
        let c = cmp(&[101.0, 103.0, 99.0, 102.0, 100.0], &gail, Some(1000.0));
        assert_eq!(verdict(&c, Claim::Equivalent).to_string(), "reproduced");
        assert_eq!(verdict(&c, Claim::Greater).kind, VerdictKind::Contradicted);
        // Clearly different and outside δ = 10 (span 100).
        let c = cmp(&[150.0, 152.0, 148.0, 151.0, 149.0], &gail, Some(100.0));
        assert_eq!(verdict(&c, Claim::Equivalent).to_string(), "contradicted (different)");
        // Clearly different: contradicted even without a reference.
        let c = cmp(&[150.0, 152.0, 148.0, 151.0, 149.0], &gail, None);
        assert_eq!(verdict(&c, Claim::Equivalent).to_string(), "contradicted (different)");
        // Not clearly different, no reference: no margin to test.
        let c = cmp(&[101.0, 103.0, 99.0, 102.0, 100.0], &gail, None);
        assert_eq!(verdict(&c, Claim::Equivalent).to_string(), "not reproduced (no expert/random reference)");
        // Noisy seeds and a margin of 10: the MDE exceeds δ.
        let c = cmp(&[100.0, 300.0, 50.0, 250.0, 160.0], &[90.0, 310.0, 40.0, 240.0, 150.0], Some(100.0));
        let v = verdict(&c, Claim::Equivalent);
        assert!(matches!(v.reason, Reason::Underpowered { margin: true, .. }), "{v}");
        // One run: nothing to say.
        let c = cmp(&[1.0], &gail, Some(100.0));
        assert_eq!(verdict(&c, Claim::Equivalent).reason, Reason::TooFewRuns);
    }
}
