//! Wall time of the parts of the fluid exchanges of a coupled run, printed at its end beside
//! the DEM's phases (as LAMMPS and LIGGGHTS print their timing breakdown): which half of an
//! exchange sets the pace. Reading the clock a few times per exchange costs nothing
//! measurable, and the results do not depend on it.

/// Wall time of the parts of the exchanges since the start of a call, summed.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExchangeTimes {
    /// Exchanges timed, and how many of them ran the fluid step beside the DEM.
    pub exchanges: u64,
    pub beside: u64,
    /// The spheres' half before the fluid step: void fraction (when not spread ahead) and the
    /// fluid forces on the spheres (s, serial).
    pub forces_from_flow_s: f64,
    /// The fluid step, on its own thread when beside (s).
    pub fluid_step_s: f64,
    /// The DEM's steps up to the next exchange, with the spreading ahead when beside (s).
    pub dem_steps_s: f64,
    /// Whole exchanges, from the forces to the end of the last DEM step (s).
    pub wall_s: f64,
}

impl ExchangeTimes {
    /// One line: "1000 exchanges, per exchange: forces from the flow 3.2 ms, fluid step 21.0
    /// ms, DEM steps 18.2 ms, whole exchange 24.7 ms; fluid step beside the DEM in 92 %".
    pub fn summary(&self) -> String {
        let per = |s: f64| s * 1e3 / self.exchanges.max(1) as f64;
        format!(
            "{} exchanges, per exchange: forces from the flow {:.1} ms, fluid step {:.1} ms, DEM steps {:.1} ms, whole exchange {:.1} ms; fluid step beside the DEM in {:.0} % of them",
            self.exchanges,
            per(self.forces_from_flow_s),
            per(self.fluid_step_s),
            per(self.dem_steps_s),
            per(self.wall_s),
            100.0 * self.beside as f64 / self.exchanges.max(1) as f64
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_gives_means_per_exchange() {
        let t = ExchangeTimes {
            exchanges: 4,
            beside: 3,
            forces_from_flow_s: 0.004,
            fluid_step_s: 0.08,
            dem_steps_s: 0.06,
            wall_s: 0.1,
        };
        assert_eq!(
            t.summary(),
            "4 exchanges, per exchange: forces from the flow 1.0 ms, fluid step 20.0 ms, DEM steps 15.0 ms, whole exchange 25.0 ms; fluid step beside the DEM in 75 % of them"
        );
    }
}
