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
}

impl Stream {
    fn tag(self) -> u64 {
        match self {
            Stream::Obstacles => 1,
            Stream::World => 2,
            Stream::Coordinator => 3,
            Stream::Faults => 4,
            Stream::Randomise => 5,
            Stream::Hunter(i) => 1000 + u64::from(i),
        }
    }
}

/// The RNG for `stream` under `seed`: same inputs, same numbers, on every machine.
pub fn stream(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream.tag());
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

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
