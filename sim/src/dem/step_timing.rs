//! Wall time per phase of [`super::DemState::step`], as LAMMPS and LIGGGHTS print at the end
//! of a run (their "Pair", "Neigh", "Modify" rows). Off unless asked for: reading the clock
//! costs ≈ 20 ns a phase, and the results do not depend on it.

use std::time::{Duration, Instant};

/// The phases of a DEM step, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// First half kick and drift of the bodies, sphere positions and velocities.
    KickDrift = 0,
    /// The neighbour-list check, and the rebuild when a sphere moved half the skin.
    Neighbors = 1,
    /// Pair and wall contact forces.
    Forces = 2,
    /// Sums per body and the second half kick.
    FinalKick = 3,
}

/// Every phase, in step order.
pub const PHASES: [Phase; 4] = [
    Phase::KickDrift,
    Phase::Neighbors,
    Phase::Forces,
    Phase::FinalKick,
];

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::KickDrift => "kick-drift",
            Phase::Neighbors => "neighbour list",
            Phase::Forces => "contact forces",
            Phase::FinalKick => "final kick",
        }
    }
}

/// Wall time of each phase summed over `steps` steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimes {
    pub phase: [Duration; 4],
    pub steps: u64,
}

impl StepTimes {
    /// Mean wall time of `phase` per step (µs).
    pub fn us_per_step(&self, phase: Phase) -> f64 {
        self.phase[phase as usize].as_secs_f64() * 1e6 / self.steps.max(1) as f64
    }

    /// Wall time of all four phases (s).
    pub fn total_s(&self) -> f64 {
        self.phase.iter().map(Duration::as_secs_f64).sum()
    }

    /// Share of each phase in the time of all four.
    pub fn fractions(&self) -> [f64; 4] {
        let total = self.total_s();
        self.phase.map(|d| {
            if total > 0.0 {
                d.as_secs_f64() / total
            } else {
                0.0
            }
        })
    }

    /// One line: "kick-drift 19 % (12.1 µs/step), …".
    pub fn summary(&self) -> String {
        let share = self.fractions();
        PHASES
            .iter()
            .map(|&p| {
                format!(
                    "{} {:.0} % ({:.1} µs/step)",
                    p.name(),
                    100.0 * share[p as usize],
                    self.us_per_step(p)
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Marks the ends of the phases of one step; does nothing when timing is off.
pub struct Lap {
    last: Option<Instant>,
}

impl Lap {
    pub fn start(on: bool) -> Self {
        Lap {
            last: on.then(Instant::now),
        }
    }

    /// `phase` ended now: its time since the last mark goes to `times`.
    pub fn done(&mut self, times: &mut Option<StepTimes>, phase: Phase) {
        if let (Some(last), Some(t)) = (self.last, times.as_mut()) {
            let now = Instant::now();
            t.phase[phase as usize] += now - last;
            self.last = Some(now);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_add_up_and_the_summary_names_every_phase() {
        let mut t = StepTimes {
            steps: 10,
            ..StepTimes::default()
        };
        for (p, us) in PHASES.iter().zip([20u64, 2, 60, 18]) {
            t.phase[*p as usize] = Duration::from_micros(us * 10);
        }
        let f = t.fractions();
        assert!((f.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((f[Phase::Forces as usize] - 0.6).abs() < 1e-12);
        assert!((t.us_per_step(Phase::KickDrift) - 20.0).abs() < 1e-9);
        let s = t.summary();
        assert!(s.starts_with("kick-drift 20 % (20.0 µs/step)"), "{s}");
        for p in PHASES {
            assert!(s.contains(p.name()), "{s}");
        }
    }
}
