//! Building one generation's trial vectors: mutation, binomial crossover and
//! bound handling (Storn & Price 1997; Price, Storn & Lampinen 2005).
//!
//! For target `i`, the mutant is `v = x_base + F (x_r1 − x_r2)` with `r1`,
//! `r2` and `i` mutually distinct; the base is a fourth distinct random
//! vector `r0` for DE/rand/1/bin and the current best for DE/best/1/bin. The
//! trial takes component `j` from the mutant when `j = j_rand` (one random
//! index per trial, so every trial differs from its target even with
//! `CR = 0`) or when a uniform draw is below `CR`, else from the target.
//!
//! Bound handling is *bounce-back* (Price, Storn & Lampinen 2005, §4.3.1): a
//! mutant component below `lower` is replaced by a uniform point between the
//! base's component and `lower` (likewise above `upper`). Unlike clipping it
//! does not pile vectors up on the bound, and unlike reinitialization it keeps
//! the search near the base, so optima on or near a bound stay reachable.
//!
//! All random draws come, in a fixed order, from the one generator passed in,
//! which is what makes the run reproducible from its seed.

use super::population::{uniform_in, Population};
use super::Strategy;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// How trials are built from a population.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Variation<'a> {
    pub(crate) strategy: Strategy,
    pub(crate) mutation_factor: f64,
    pub(crate) crossover_rate: f64,
    pub(crate) bounds: &'a [(f64, f64)],
}

impl Variation<'_> {
    /// Writes the trial for every target of `pop` into `trials` (same layout
    /// as the population buffer). Every trial lies inside the bounds.
    pub(crate) fn build_trials(&self, pop: &Population, rng: &mut ChaCha8Rng, trials: &mut [f64]) {
        let dim = pop.dim;
        let np = pop.len();
        for (i, trial) in trials.chunks_exact_mut(dim).enumerate() {
            let (base, r1, r2) = match self.strategy {
                Strategy::Rand1Bin => {
                    let [r0, r1, r2] = distinct_indices(np, i, rng);
                    (r0, r1, r2)
                }
                Strategy::Best1Bin => {
                    let [r1, r2] = distinct_indices(np, i, rng);
                    (pop.best, r1, r2)
                }
            };
            let (target, base, x1, x2) = (pop.row(i), pop.row(base), pop.row(r1), pop.row(r2));
            let j_rand = rng.random_range(0..dim);
            for j in 0..dim {
                trial[j] = if j == j_rand || rng.random::<f64>() < self.crossover_rate {
                    let v = base[j] + self.mutation_factor * (x1[j] - x2[j]);
                    bounce_back(v, base[j], self.bounds[j], rng)
                } else {
                    target[j]
                };
            }
        }
    }
}

/// `K` indices drawn uniformly without replacement from `0..np` minus
/// `exclude`. Each draw picks a rank among the indices still free and maps it
/// past the taken ones (kept sorted), so there is no rejection loop.
/// Requires `np > K`.
fn distinct_indices<const K: usize>(np: usize, exclude: usize, rng: &mut ChaCha8Rng) -> [usize; K] {
    const { assert!(K <= 3, "room for the target and three more indices") };
    let mut taken = [exclude; 4];
    let mut out = [0; K];
    for (k, slot) in out.iter_mut().enumerate() {
        let n_taken = k + 1;
        let mut r = rng.random_range(0..np - n_taken);
        for &t in &taken[..n_taken] {
            if r >= t {
                r += 1;
            }
        }
        let at = taken[..n_taken].partition_point(|&t| t < r);
        taken.copy_within(at..n_taken, at + 1);
        taken[at] = r;
        *slot = r;
    }
    out
}

/// The bounce-back rule for one mutant component `v` built on `base` (which
/// is inside the bounds). A NaN `v` (overflow in `F (x_r1 − x_r2)` on a huge
/// box) falls through to the lower branch, so the result is always in bounds.
fn bounce_back(v: f64, base: f64, (lo, hi): (f64, f64), rng: &mut ChaCha8Rng) -> f64 {
    if v >= lo && v <= hi {
        v
    } else if v > hi {
        uniform_in(base, hi, rng)
    } else {
        uniform_in(lo, base, rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{any, prop_assert, prop_assert_eq, proptest};
    use rand::SeedableRng;

    fn random_population(np: usize, bounds: &[(f64, f64)], seed: u64) -> Population {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pop = Population::uniform(np, bounds, &mut rng);
        pop.best = np / 2;
        pop
    }

    fn trials_of(
        pop: &Population,
        strategy: Strategy,
        (mutation_factor, crossover_rate): (f64, f64),
        bounds: &[(f64, f64)],
        seed: u64,
    ) -> Vec<f64> {
        let variation = Variation {
            strategy,
            mutation_factor,
            crossover_rate,
            bounds,
        };
        let mut trials = vec![0.0; pop.x.len()];
        variation.build_trials(pop, &mut ChaCha8Rng::seed_from_u64(seed), &mut trials);
        trials
    }

    fn differing_components(a: &[f64], b: &[f64]) -> usize {
        a.iter().zip(b).filter(|(x, y)| x != y).count()
    }

    #[test]
    fn crossover_rate_zero_changes_exactly_one_component_of_every_trial() {
        let bounds = vec![(-10.0, 10.0); 10];
        for strategy in [Strategy::Rand1Bin, Strategy::Best1Bin] {
            let pop = random_population(100, &bounds, 7);
            let trials = trials_of(&pop, strategy, (0.5, 0.0), &bounds, 8);
            for (i, trial) in trials.chunks_exact(10).enumerate() {
                assert_eq!(
                    differing_components(trial, pop.row(i)),
                    1,
                    "{strategy:?} trial {i}"
                );
            }
        }
    }

    #[test]
    fn crossover_rate_one_takes_every_component_from_the_mutant() {
        // With CR = 1 and no component out of bounds the trial is the mutant,
        // so for best1bin `trial − best` is F times a difference of two rows.
        let bounds = vec![(-1e6, 1e6); 3];
        let pop = random_population(10, &[(-1.0, 1.0); 3], 3);
        let trials = trials_of(&pop, Strategy::Best1Bin, (0.5, 1.0), &bounds, 4);
        for (i, trial) in trials.chunks_exact(3).enumerate() {
            let found = (0..10).any(|r1| {
                (0..10).any(|r2| {
                    r1 != r2
                        && r1 != i
                        && r2 != i
                        && (0..3).all(|j| {
                            trial[j] == pop.best_row()[j] + 0.5 * (pop.row(r1)[j] - pop.row(r2)[j])
                        })
                })
            });
            assert!(found, "trial {i} is not best + F (x_r1 - x_r2)");
        }
    }

    proptest! {
        #[test]
        fn distinct_indices_are_distinct_in_range_and_avoid_the_target(
            np in 4usize..12, exclude_raw in 0usize..12, seed in any::<u64>()
        ) {
            let exclude = exclude_raw % np;
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let [a, b, c] = distinct_indices::<3>(np, exclude, &mut rng);
            let mut all = vec![a, b, c, exclude];
            prop_assert!(all.iter().all(|&k| k < np));
            all.sort_unstable();
            all.dedup();
            prop_assert_eq!(all.len(), 4);
        }

        #[test]
        fn trials_stay_inside_the_bounds(
            np in 4usize..30, dim in 1usize..6, f in 0.01f64..2.0, cr in 0.0f64..1.0,
            best1 in any::<bool>(), seed in any::<u64>()
        ) {
            let bounds: Vec<(f64, f64)> = (0..dim).map(|j| (-(j as f64) - 0.5, 2.0 * j as f64 + 0.1)).collect();
            let pop = random_population(np, &bounds, seed);
            let strategy = if best1 { Strategy::Best1Bin } else { Strategy::Rand1Bin };
            let trials = trials_of(&pop, strategy, (f, cr), &bounds, seed ^ 1);
            for (i, trial) in trials.chunks_exact(dim).enumerate() {
                prop_assert!(differing_components(trial, pop.row(i)) >= 1);
                for (j, &t) in trial.iter().enumerate() {
                    prop_assert!(t >= bounds[j].0 && t <= bounds[j].1, "trial {} component {} = {}", i, j, t);
                }
            }
        }
    }

    #[test]
    fn every_index_is_drawn_roughly_uniformly() {
        // 4 free indices out of np = 5: each should appear in a draw of 3 with
        // probability 3/4. 40,000 draws: the standard error of the frequency is
        // sqrt(0.75·0.25/40000) ≈ 0.0022, so 0.02 is a 9-sigma tolerance.
        const FREQUENCY_TOL: f64 = 0.02;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut counts = [0usize; 5];
        let n = 40_000;
        for _ in 0..n {
            for k in distinct_indices::<3>(5, 2, &mut rng) {
                counts[k] += 1;
            }
        }
        assert_eq!(counts[2], 0);
        for k in [0, 1, 3, 4] {
            let freq = counts[k] as f64 / n as f64;
            assert!(
                (freq - 0.75).abs() < FREQUENCY_TOL,
                "index {k}: frequency {freq}"
            );
        }
    }
}
