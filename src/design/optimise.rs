//! Constrained global optimisation of one objective: a particle swarm (argmin's
//! `ParticleSwarm`, seeded, its initial swarm taken from the sweep's best designs) followed by
//! a Nelder–Mead polish (argmin's `NelderMead`) from the swarm's best.
//!
//! Both run on the unit cube u ∈ [0, 1]ⁿ of the free parameters (x = lo + (hi − lo)·u), so
//! every parameter has the same scale. The task is the constraint, by the feasibility rule of
//! Deb (2000): a feasible point is better than every infeasible one, and infeasible points are
//! ranked by their violation. It is encoded as one cost, which both methods only compare:
//!
//! ```text
//!   cost(u) = f(u)                          if u is feasible
//!           = PENALTY · (1 + violation(u))  otherwise (violation > 0; points outside the cube
//!                                           violate by their distance to it)
//! ```
//!
//! with PENALTY far above any objective value. The history of every evaluation is kept (in a
//! deterministic order: the swarm's batches are evaluated in parallel and recorded in order).

use std::borrow::Borrow;
use std::sync::Mutex;

use argmin::core::{CostFunction, Error, Executor, SendAlias, State, SyncAlias};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::{Particle, ParticleSwarm};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

pub use super::file::OptimiseSettings;

/// Cost of an infeasible point per unit of (1 + violation): above any objective value.
pub const PENALTY: f64 = 1e10;

/// The outcome of one evaluation: the objective to minimise (NaN if undefined) and the
/// violation of the constraints (0 when feasible).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// The value to minimise.
    pub objective: f64,
    /// How far the constraints are broken (≥ 0; 0 = feasible).
    pub violation: f64,
}

impl Trial {
    /// Whether the point is feasible.
    pub fn feasible(&self) -> bool {
        self.violation == 0.0 && self.objective.is_finite()
    }
    /// The penalised cost of the module docs.
    pub fn cost(&self) -> f64 {
        if self.feasible() {
            self.objective
        } else {
            PENALTY * (1.0 + self.violation.max(1e-12))
        }
    }
}

/// One evaluation in the history.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryPoint {
    /// 1-based evaluation number.
    pub evaluation: usize,
    /// `"swarm"` or `"polish"`.
    pub phase: &'static str,
    /// The objective there (NaN when infeasible).
    pub objective: f64,
    /// Whether it was feasible.
    pub feasible: bool,
    /// The best feasible objective so far, the seeds included (NaN before any).
    pub best: f64,
}

/// The result of [`minimise`].
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    /// The best point (parameter units).
    pub x: Vec<f64>,
    /// Its trial.
    pub trial: Trial,
    /// Every evaluation, in order (the seeds are not re-evaluated and not included).
    pub history: Vec<HistoryPoint>,
    /// The best after the swarm, before the polish (parameter units).
    pub swarm_best: Vec<f64>,
}

/// The evaluation log: the history, the current phase, the best (cost, u, trial) so far.
type Log = (
    Vec<HistoryPoint>,
    &'static str,
    Option<(f64, Vec<f64>, Trial)>,
);

struct Objective<'f> {
    bounds: &'f [[f64; 2]],
    f: &'f (dyn Fn(&[f64]) -> Trial + Sync),
    log: Mutex<Log>,
}

impl Objective<'_> {
    fn to_x(&self, u: &[f64]) -> Vec<f64> {
        self.bounds
            .iter()
            .zip(u)
            .map(|([lo, hi], u)| lo + (hi - lo) * u)
            .collect()
    }
    fn trial(&self, u: &[f64]) -> Trial {
        let outside: f64 = u.iter().map(|&v| (-v).max(0.0) + (v - 1.0).max(0.0)).sum();
        if outside > 0.0 || u.iter().any(|v| !v.is_finite()) {
            return Trial {
                objective: f64::NAN,
                violation: 1.0 + outside.min(1e6),
            };
        }
        (self.f)(&self.to_x(u))
    }
    fn record(&self, u: &[f64], t: Trial) {
        let mut log = self.log.lock().expect("not poisoned");
        let (history, phase, best) = &mut *log;
        // The best so far starts from the seeds' best feasible point.
        let prev = history.last().map_or_else(
            || {
                best.as_ref()
                    .filter(|b| b.2.feasible())
                    .map_or(f64::NAN, |b| b.2.objective)
            },
            |h| h.best,
        );
        let c = t.cost();
        if best.as_ref().is_none_or(|(b, _, _)| c < *b) {
            *best = Some((c, u.to_vec(), t));
        }
        let obj = if t.feasible() { t.objective } else { f64::NAN };
        history.push(HistoryPoint {
            evaluation: history.len() + 1,
            phase,
            objective: obj,
            feasible: t.feasible(),
            // A feasible objective replaces the best when it is smaller or there is none yet.
            best: if t.feasible() && (prev.is_nan() || obj < prev) {
                obj
            } else {
                prev
            },
        });
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, Error> {
        let t = self.trial(u);
        self.record(u, t);
        Ok(t.cost())
    }

    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, Error>
    where
        P: Borrow<Vec<f64>> + SyncAlias,
        f64: SendAlias,
        Self: SyncAlias,
    {
        let us: Vec<Vec<f64>> = params.iter().map(|p| p.borrow().clone()).collect();
        let trials: Vec<Trial> = us
            .par_iter()
            .with_max_len(1)
            .map(|u| self.trial(u))
            .collect();
        for (u, t) in us.iter().zip(&trials) {
            self.record(u, *t);
        }
        Ok(trials.iter().map(Trial::cost).collect())
    }
}

/// Minimises `f` over the box `bounds` (parameter units): swarm, then polish (module docs).
/// `seeds` are points already evaluated (e.g. the sweep's best), used as the initial swarm
/// in order; the rest of the swarm is drawn at random (seeded).
pub fn minimise(
    bounds: &[[f64; 2]],
    f: &(dyn Fn(&[f64]) -> Trial + Sync),
    seeds: &[(Vec<f64>, Trial)],
    settings: &OptimiseSettings,
) -> Result<Optimum, String> {
    let n = bounds.len();
    let problem = Objective {
        bounds,
        f,
        log: Mutex::new((Vec::new(), "swarm", None)),
    };
    let to_u = |x: &[f64]| -> Vec<f64> {
        bounds
            .iter()
            .zip(x)
            .map(|([lo, hi], x)| ((x - lo) / (hi - lo)).clamp(0.0, 1.0))
            .collect()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed);
    let np = settings.particles.max(2);
    // The initial swarm: the seeds, then random points (evaluated now), with random velocities.
    let mut particles: Vec<Particle<Vec<f64>, f64>> = Vec::with_capacity(np);
    for (x, t) in seeds.iter().take(np) {
        let u = to_u(x);
        problem.record_seed(&u, *t);
        let v = (0..n).map(|_| rng.random_range(-0.1..0.1)).collect();
        particles.push(Particle::new(u, t.cost(), v));
    }
    let fresh: Vec<Vec<f64>> = (particles.len()..np)
        .map(|_| (0..n).map(|_| rng.random::<f64>()).collect())
        .collect();
    let costs = problem.bulk_cost(&fresh).map_err(|e| e.to_string())?;
    for (u, c) in fresh.into_iter().zip(costs) {
        let v = (0..n).map(|_| rng.random_range(-0.1..0.1)).collect();
        particles.push(Particle::new(u, c, v));
    }
    let swarm_rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed ^ 0x5eed);
    let solver = ParticleSwarm::new((vec![0.0; n], vec![1.0; n]), np).with_rng_generator(swarm_rng);
    let res = Executor::new(problem, solver)
        .configure(|s| s.population(particles).max_iters(settings.iterations))
        .run()
        .map_err(|e| e.to_string())?;
    let problem = res.problem.problem.ok_or("the swarm lost its problem")?;
    let swarm_u = problem
        .log
        .lock()
        .expect("not poisoned")
        .2
        .as_ref()
        .map(|(_, u, _)| u.clone())
        .ok_or("no point was evaluated")?;

    // Polish: a simplex of side 5 % of the cube around the swarm's best, inside the cube.
    problem.log.lock().expect("not poisoned").1 = "polish";
    let mut simplex = vec![swarm_u.clone()];
    for j in 0..n {
        let mut v = swarm_u.clone();
        v[j] = if v[j] + 0.05 <= 1.0 {
            v[j] + 0.05
        } else {
            v[j] - 0.05
        };
        simplex.push(v);
    }
    let problem = if settings.polish_iterations > 0 {
        let nm = NelderMead::new(simplex)
            .with_sd_tolerance(1e-12)
            .map_err(|e| e.to_string())?;
        let res = Executor::new(problem, nm)
            .configure(|s| s.max_iters(settings.polish_iterations))
            .run()
            .map_err(|e| e.to_string())?;
        let _ = res.state().get_best_param();
        res.problem.problem.ok_or("the polish lost its problem")?
    } else {
        problem
    };
    let (history, _, best) = problem.log.into_inner().expect("not poisoned");
    let (_, u, trial) = best.ok_or("no point was evaluated")?;
    let to_x = |u: &[f64]| -> Vec<f64> {
        bounds
            .iter()
            .zip(u)
            .map(|([lo, hi], u)| lo + (hi - lo) * u)
            .collect()
    };
    Ok(Optimum {
        x: to_x(&u),
        trial,
        history,
        swarm_best: to_x(&swarm_u),
    })
}

impl Objective<'_> {
    /// A seed enters the best-so-far without counting as an evaluation.
    fn record_seed(&self, u: &[f64], t: Trial) {
        let mut log = self.log.lock().expect("not poisoned");
        let c = t.cost();
        if log.2.as_ref().is_none_or(|(b, _, _)| c < *b) {
            log.2 = Some((c, u.to_vec(), t));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(seed: u64) -> OptimiseSettings {
        OptimiseSettings {
            particles: 40,
            iterations: 150,
            polish_iterations: 400,
            seed,
        }
    }

    /// Rosenbrock's function on the disk x² + y² ≤ 2 (a textbook constrained test problem):
    /// the minimum f = 0 at (1, 1) lies on the boundary of the disk, so the constraint is
    /// active there.
    #[test]
    fn rosenbrock_on_a_disk() {
        let f = |x: &[f64]| {
            let g = x[0] * x[0] + x[1] * x[1] - 2.0;
            let obj = (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
            Trial {
                objective: obj,
                violation: g.max(0.0),
            }
        };
        for seed in [1, 2, 3] {
            let opt = minimise(&[[-1.5, 1.5], [-1.5, 1.5]], &f, &[], &settings(seed)).unwrap();
            assert!(opt.trial.feasible());
            assert!(
                (opt.x[0] - 1.0).abs() < 2e-3 && (opt.x[1] - 1.0).abs() < 4e-3,
                "seed {seed}: {:?} f = {}",
                opt.x,
                opt.trial.objective
            );
            assert!(opt.trial.objective < 1e-5);
        }
    }

    /// Mishra's bird function, constrained: f = sin(y) e^{(1−cos x)²} + cos(x) e^{(1−sin y)²} +
    /// (x − y)² subject to (x + 5)² + (y + 5)² < 25 on [−10, 0] × [−6.5, 0]; the global
    /// minimum f = −106.7645367 at (−3.1302468, −1.5821422) (several local minima).
    #[test]
    fn mishra_bird_constrained() {
        let f = |x: &[f64]| {
            let (a, b) = (x[0], x[1]);
            let obj = b.sin() * (1.0 - a.cos()).powi(2).exp()
                + a.cos() * (1.0 - b.sin()).powi(2).exp()
                + (a - b).powi(2);
            Trial {
                objective: obj,
                violation: ((a + 5.0).powi(2) + (b + 5.0).powi(2) - 25.0).max(0.0),
            }
        };
        let opt = minimise(&[[-10.0, 0.0], [-6.5, 0.0]], &f, &[], &settings(7)).unwrap();
        assert!(
            (opt.trial.objective + 106.764_536_7).abs() < 1e-5,
            "{:?} {}",
            opt.x,
            opt.trial.objective
        );
        assert!((opt.x[0] + 3.130_246_8).abs() < 1e-3 && (opt.x[1] + 1.582_142_2).abs() < 1e-3);
    }

    #[test]
    fn history_is_deterministic_and_monotone() {
        let f = |x: &[f64]| Trial {
            objective: (x[0] - 0.3).powi(2),
            violation: 0.0,
        };
        let s = OptimiseSettings {
            particles: 8,
            iterations: 10,
            polish_iterations: 20,
            seed: 4,
        };
        let a = minimise(&[[0.0, 1.0]], &f, &[], &s).unwrap();
        let b = minimise(&[[0.0, 1.0]], &f, &[], &s).unwrap();
        assert_eq!(a, b);
        assert!(a
            .history
            .windows(2)
            .all(|w| w[1].best <= w[0].best || w[0].best.is_nan()));
        assert!((a.x[0] - 0.3).abs() < 1e-4);
    }
}
