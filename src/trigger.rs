//! When a periodic action fires, said one way for every action (as
//! HOOMD-blue's triggers): every N steps, every t time units (converted to
//! whole steps of `dt`), or every s wall-clock seconds. T1 passes, sanity
//! checks, observers, trajectory frames and checkpoints all use these.
//!
//! A leaf module: it imports nothing of the crate, so every layer may use it.

use std::time::Instant;

/// A time interval in whole steps of `dt`, rounded, at least 1: how every
/// "every t time units" of a scene becomes a step period.
pub fn steps_of(time: f64, dt: f64) -> u64 {
    ((time / dt).round() as u64).max(1)
}

/// A periodic action on the step counter. Steps count from 1 (step 0 is
/// the state a run starts from, at which every period fires).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Trigger {
    /// Never fires.
    Never,
    /// Fires at the steps that are multiples of the period (>= 1).
    Steps(u64),
}

impl Trigger {
    /// Every `n` steps; `n = 0` means never.
    pub fn every_steps(n: u64) -> Self {
        if n == 0 {
            Trigger::Never
        } else {
            Trigger::Steps(n)
        }
    }

    /// Every `time` time units, as whole steps of `dt` (at least 1).
    pub fn every_time(time: f64, dt: f64) -> Self {
        Trigger::Steps(steps_of(time, dt))
    }

    /// Whether the action fires at `step`.
    #[inline]
    pub fn fires(self, step: u64) -> bool {
        match self {
            Trigger::Never => false,
            Trigger::Steps(n) => step.is_multiple_of(n),
        }
    }

    /// The period in steps, if it fires at all.
    pub fn period(self) -> Option<u64> {
        match self {
            Trigger::Never => None,
            Trigger::Steps(n) => Some(n),
        }
    }
}

/// A periodic action on the wall clock: fires when `seconds` have passed
/// since it last fired (or since it was made). Not part of a checkpoint
/// (wall time does not resume).
#[derive(Clone, Copy, Debug)]
pub struct WallTrigger {
    seconds: f64,
    last: Instant,
}

impl WallTrigger {
    /// Every `seconds` (0: never).
    pub fn every_seconds(seconds: f64) -> Self {
        Self {
            seconds,
            last: Instant::now(),
        }
    }

    /// Whether the period has passed; firing restarts it.
    pub fn fires(&mut self) -> bool {
        let due = self.seconds > 0.0 && self.last.elapsed().as_secs_f64() > self.seconds;
        if due {
            self.restart();
        }
        due
    }

    /// Starts the period again now (the action ran for another reason).
    pub fn restart(&mut self) {
        self.last = Instant::now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_triggers_fire_on_multiples_only() {
        let t = Trigger::every_time(0.05, 0.01);
        assert_eq!(t, Trigger::Steps(5));
        let fired: Vec<u64> = (0..=12).filter(|&s| t.fires(s)).collect();
        assert_eq!(fired, [0, 5, 10]);
        assert!(!(1..1000).any(|s| Trigger::every_steps(0).fires(s)));
        assert_eq!(Trigger::every_time(0.001, 0.01), Trigger::Steps(1));
    }

    #[test]
    fn a_wall_trigger_of_zero_seconds_never_fires() {
        let mut w = WallTrigger::every_seconds(0.0);
        assert!(!w.fires());
        let mut w = WallTrigger::every_seconds(1e-9);
        std::thread::sleep(std::time::Duration::from_millis(1));
        assert!(w.fires());
        let mut w = WallTrigger::every_seconds(3600.0);
        assert!(!w.fires());
    }
}
