//! The fold policy (`run.fold_grace`): a cell fold that the vertex models'
//! repair could not undo at a T1 pass is followed across passes; most are
//! undone by the motion within a few passes, and one that lasts longer than
//! the grace is untangled (`Tissue::untangle`) or fails the run.

/// Folds the vertex models' repair left, followed across steps
/// (`run.fold_grace`): most are undone by the motion within a few T1
/// passes (their counts and lengths at tau_delta = 30:
/// `benchmarks/results/extreme-cycling.md`).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct FoldEpisodes {
    /// First step of the fold now open, if one is.
    pub(crate) since: Option<u64>,
    /// Episodes begun (a repair pass left a fold after one without).
    pub episodes: u64,
    /// Length of the longest episode so far (steps).
    pub longest_steps: u64,
}

impl FoldEpisodes {
    /// Takes the state after the topology maintenance of `step` and returns
    /// the age of the open episode (steps), if one is open.
    pub(crate) fn update(&mut self, step: u64, folded: bool) -> Option<u64> {
        match (folded, self.since) {
            (true, None) => {
                self.since = Some(step);
                self.episodes += 1;
            }
            (false, Some(_)) => self.since = None,
            _ => {}
        }
        let age = self.since.map(|s| step - s);
        self.longest_steps = self.longest_steps.max(age.unwrap_or(0));
        age
    }

    /// Closes the open episode (the state was made valid by other means
    /// than the motion: an untangling).
    pub(crate) fn close(&mut self) {
        self.since = None;
    }
}

#[cfg(test)]
mod tests {
    use super::FoldEpisodes;

    /// An episode opens at the first pass that leaves a fold, ages with
    /// the steps, closes at the first pass without one, and the longest
    /// age is kept.
    #[test]
    fn fold_episodes_open_age_and_close() {
        let mut f = FoldEpisodes::default();
        assert_eq!(f.update(5, false), None);
        assert_eq!(f.update(10, true), Some(0));
        assert_eq!(f.update(15, true), Some(5));
        assert_eq!(f.update(20, true), Some(10));
        assert_eq!(f.update(25, false), None);
        assert_eq!(f.update(30, true), Some(0));
        assert_eq!(f.update(35, false), None);
        assert_eq!((f.episodes, f.longest_steps), (2, 10));
    }
}
