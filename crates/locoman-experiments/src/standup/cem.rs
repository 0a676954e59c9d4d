//! The cross-entropy method over a box: sample a Gaussian population, keep the best
//! (the elites), refit the Gaussian to them, repeat.
//!
//! Why by hand: the stand-up's cost comes from whole-robot simulations that succeed or fail
//! abruptly (the trunk reaches the seat or falls back onto four feet), so gradient and
//! simplex methods do not apply, and each generation's rollouts must run in parallel, one
//! simulator per thread. The method is a few dozen lines; the crates that offer it bring
//! their own executors and random-number stacks for no gain here.

/// Settings of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct CemSettings {
    /// Candidates per generation.
    pub population: usize,
    /// Candidates kept to refit the distribution.
    pub elites: usize,
    /// Generations.
    pub generations: usize,
    /// Initial standard deviation, as a fraction of each parameter's range.
    pub initial_spread: f64,
    /// Smallest standard deviation, as a fraction of each range (keeps the search alive).
    pub min_spread: f64,
    /// Seed of the sampler.
    pub seed: u64,
}

impl Default for CemSettings {
    fn default() -> Self {
        Self {
            population: 32,
            elites: 8,
            generations: 20,
            initial_spread: 0.08,
            min_spread: 0.02,
            seed: 1,
        }
    }
}

/// A searched point and its cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// The parameters.
    pub x: Vec<f64>,
    /// Their cost (lower is better).
    pub cost: f64,
}

/// A small deterministic generator (xorshift64*), with normal samples by Box–Muller.
#[derive(Debug, Clone)]
pub struct Sampler(u64);

impl Sampler {
    /// A generator from a seed (0 is replaced by a fixed odd constant).
    pub fn new(seed: u64) -> Self {
        Self(if seed == 0 {
            0x9E37_79B9_7F4A_7C15
        } else {
            seed
        })
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Minimises over the box `[lower, upper]` from `start`. `evaluate` scores a whole generation
/// at once (so it can run the candidates in parallel) and returns one cost per candidate;
/// `progress` hears each generation's best. Returns the best point seen.
pub fn minimise(
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
    settings: &CemSettings,
    mut evaluate: impl FnMut(&[Vec<f64>]) -> Vec<f64>,
    mut progress: impl FnMut(usize, &Scored),
) -> Scored {
    let n = start.len();
    assert!(
        lower.len() == n && upper.len() == n,
        "bounds of another size"
    );
    let elites = settings.elites.clamp(1, settings.population.max(1));
    let range: Vec<f64> = (0..n).map(|i| upper[i] - lower[i]).collect();
    let mut mean = start.to_vec();
    let mut sd: Vec<f64> = range.iter().map(|r| r * settings.initial_spread).collect();
    let mut rng = Sampler::new(settings.seed);
    let mut best = Scored {
        x: start.to_vec(),
        cost: f64::INFINITY,
    };
    for generation in 0..settings.generations {
        let mut candidates: Vec<Vec<f64>> = (0..settings.population.max(1))
            .map(|_| {
                (0..n)
                    .map(|i| (mean[i] + sd[i] * rng.normal()).clamp(lower[i], upper[i]))
                    .collect()
            })
            .collect();
        // The current mean competes too, so a good start is never lost.
        candidates[0].clone_from(&mean);
        let costs = evaluate(&candidates);
        let mut order: Vec<usize> = (0..candidates.len()).collect();
        order.sort_by(|a, b| costs[*a].total_cmp(&costs[*b]));
        if costs[order[0]] < best.cost {
            best = Scored {
                x: candidates[order[0]].clone(),
                cost: costs[order[0]],
            };
        }
        let kept = &order[..elites.min(order.len())];
        for i in 0..n {
            let m = kept.iter().map(|&k| candidates[k][i]).sum::<f64>() / kept.len() as f64;
            let var = kept
                .iter()
                .map(|&k| (candidates[k][i] - m).powi(2))
                .sum::<f64>()
                / kept.len() as f64;
            mean[i] = m;
            sd[i] = var.sqrt().max(range[i] * settings.min_spread);
        }
        progress(generation, &best);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_minimum_of_a_shifted_bowl_inside_the_box() {
        let target = [0.3, -1.2, 2.0];
        let bowl = |x: &[f64]| x.iter().zip(target).map(|(a, b)| (a - b).powi(2)).sum();
        let settings = CemSettings {
            generations: 40,
            initial_spread: 0.3,
            min_spread: 0.0,
            ..CemSettings::default()
        };
        let best = minimise(
            &[0.0, 0.0, 0.0],
            &[-3.0; 3],
            &[3.0; 3],
            &settings,
            |c| c.iter().map(|x| bowl(x)).collect(),
            |_, _| {},
        );
        assert!(best.cost < 1e-4, "{best:?}");
    }

    #[test]
    fn stays_in_the_box_and_keeps_a_good_start() {
        let settings = CemSettings {
            generations: 5,
            ..CemSettings::default()
        };
        let mut seen_outside = false;
        let best = minimise(
            &[1.0],
            &[0.0],
            &[1.0],
            &settings,
            |c| {
                seen_outside |= c.iter().any(|x| !(0.0..=1.0).contains(&x[0]));
                c.iter().map(|x| -x[0]).collect()
            },
            |_, _| {},
        );
        assert!(!seen_outside);
        assert_eq!(best.x, vec![1.0]);
    }
}
