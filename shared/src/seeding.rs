//! One reproducible ChaCha stream per consumer, derived from the scenario seed.
//!
//! Never a thread RNG or `StdRng` in simulation code: the stream of `StdRng` may change
//! between rand versions, ChaCha8's is fixed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Who consumes a stream; each gets an independent one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Placement of random obstacles while resolving a scenario.
    Obstacles,
    /// The world's sensing noise and target randomness.
    World,
    /// Hunter `i`'s planner.
    Hunter(u32),
    /// The coordinator.
    Coordinator,
    /// Random fault plans (`--kill random:K`).
    Faults,
    /// `[randomise]`: hunter starts, target start, behaviour and speed.
    Randomise,
    /// The wind's gusts.
    Wind,
    /// What hunter `i` misses and how its own estimate wanders (the world draws it).
    Sensing(u32),
    /// What hunter `i`'s radio loses and how late it is: drawn at a position of its own for
    /// every (sender, tick), not in arrival order ([`link_draws`]).
    Link(u32),
}

impl Stream {
    fn tag(self) -> u64 {
        match self {
            Stream::Obstacles => 1,
            Stream::World => 2,
            Stream::Coordinator => 3,
            Stream::Faults => 4,
            Stream::Randomise => 5,
            Stream::Wind => 6,
            Stream::Hunter(i) => 1000 + u64::from(i),
            Stream::Sensing(i) => 2000 + u64::from(i),
            Stream::Link(i) => 3000 + u64::from(i),
        }
    }
}

/// The RNG for `stream` under `seed`: same inputs, same numbers, on every machine.
pub fn stream(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream.tag());
    rng
}

/// Two uniform draws in [0, 1) for a message from `sender` at `tick`, as seen by `receiver`:
/// the same numbers whatever else the receiver drew before, so a link loses the same messages
/// whichever order they arrive in. ChaCha's stream is addressable: each (sender, tick) has its
/// own four words of `receiver`'s link stream.
pub fn link_draws(seed: u64, receiver: u32, sender: u32, tick: u64) -> [f64; 2] {
    use rand::Rng as _;
    let mut rng = stream(seed, Stream::Link(receiver));
    // One slot per possible sender (the hunters and the coordinator) per tick.
    let slot = u128::from(tick) * (crate::MAX_HUNTERS as u128 + 1) + u128::from(sender);
    rng.set_word_pos(slot * 4);
    let unit = |r: &mut ChaCha8Rng| (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    [unit(&mut rng), unit(&mut rng)]
}

/// A standard normal draw, near enough: the sum of four uniforms (Irwin–Hall), bounded at ±3.5σ
/// and cheap. Hand-written: the one distribution the simulation needs, and its numbers must stay
/// the same from one rand_distr release to the next.
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    use rand::RngExt as _;
    (0..4).map(|_| rng.random_range(-1.0..1.0)).sum::<f64>() * (3.0f64 / 4.0).sqrt()
}

/// A first-order Gauss–Markov process on each of three axes (an Ornstein–Uhlenbeck process
/// sampled exactly): stationary with standard deviation `std` and correlation time `tau_s`.
/// It starts from a draw of its stationary distribution. Wind gusts and an estimate's wandering
/// bias are both this.
#[derive(Debug, Clone)]
pub struct GaussMarkov {
    std: f64,
    tau_s: f64,
    state: Option<[f64; 3]>,
}

impl GaussMarkov {
    pub fn new(std: f64, tau_s: f64) -> Self {
        Self {
            std,
            tau_s,
            state: None,
        }
    }

    /// The value `dt` s after the last one (the first call: a stationary draw). Draws nothing
    /// when `std` is 0.
    pub fn step(&mut self, dt: f64, rng: &mut ChaCha8Rng) -> [f64; 3] {
        if self.std <= 0.0 {
            return [0.0; 3];
        }
        let next = match self.state {
            None => [0, 1, 2].map(|_| self.std * gaussian(rng)),
            Some(x) => {
                let phi = (-dt / self.tau_s).exp();
                let spread = self.std * (1.0 - phi * phi).sqrt();
                x.map(|xi| phi * xi + spread * gaussian(rng))
            }
        };
        self.state = Some(next);
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn a_links_draws_depend_on_sender_and_tick_alone() {
        let a = link_draws(7, 2, 1, 40);
        assert_eq!(
            a,
            link_draws(7, 2, 1, 40),
            "the same message, the same fate"
        );
        for other in [
            link_draws(7, 2, 0, 40),
            link_draws(7, 2, 1, 41),
            link_draws(7, 3, 1, 40),
            link_draws(8, 2, 1, 40),
        ] {
            assert_ne!(a, other);
        }
        // Uniform: a million draws' mean and spread.
        let draws: Vec<f64> = (0..500_000u64)
            .flat_map(|t| link_draws(1, 0, (t % 5) as u32, t / 5))
            .collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        assert!((mean - 0.5).abs() < 0.002, "{mean}");
        assert!(draws.iter().all(|d| (0.0..1.0).contains(d)));
        let below = draws.iter().filter(|&&d| d < 0.2).count() as f64 / draws.len() as f64;
        assert!((below - 0.2).abs() < 0.002, "{below}");
    }

    #[test]
    fn a_gauss_markov_process_keeps_its_spread_and_its_memory() {
        let mut rng = stream(3, Stream::Wind);
        let (std, tau, dt) = (1.5, 3.0, 0.1);
        let mut gm = GaussMarkov::new(std, tau);
        let xs: Vec<f64> = (0..200_000).map(|_| gm.step(dt, &mut rng)[0]).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!((var.sqrt() - std).abs() < 0.1, "σ = {}", var.sqrt());
        // One correlation time apart, the correlation is e^-1.
        let lag = (tau / dt) as usize;
        let cov = xs
            .windows(lag + 1)
            .map(|w| (w[0] - mean) * (w[lag] - mean))
            .sum::<f64>()
            / (xs.len() - lag) as f64;
        assert!((cov / var - (-1.0f64).exp()).abs() < 0.05, "{}", cov / var);
        let mut still = GaussMarkov::new(0.0, tau);
        let before = rng.clone();
        assert_eq!(still.step(dt, &mut rng), [0.0; 3]);
        assert_eq!(rng, before, "a process of no spread draws nothing");
    }

    #[test]
    fn same_seed_same_stream_and_streams_differ() {
        let a: Vec<u64> = (0..4)
            .map(|_| stream(5, Stream::Hunter(1)).next_u64())
            .collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        let mut h1 = stream(5, Stream::Hunter(1));
        let mut h2 = stream(5, Stream::Hunter(2));
        assert_ne!(h1.next_u64(), h2.next_u64());
        let mut other_seed = stream(6, Stream::Hunter(1));
        assert_ne!(
            stream(5, Stream::Hunter(1)).next_u64(),
            other_seed.next_u64()
        );
    }
}
