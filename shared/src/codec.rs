//! The one place that encodes and decodes structured data for the wire (the resolved scenario
//! sent to every process). bincode 2 is pinned: its 3.x is a tombstone, so swapping to a
//! maintained format (postcard, wincode) is a change to this file only.

use serde::{Serialize, de::DeserializeOwned};

#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    #[error("encode: {0}")]
    Encode(#[from] bincode::error::EncodeError),
    #[error("decode: {0}")]
    Decode(#[from] bincode::error::DecodeError),
    #[error("decode: {0} trailing bytes")]
    Trailing(usize),
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<{ 1 << 20 }>()
}

pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, CodecError> {
    Ok(bincode::serde::encode_to_vec(value, config())?)
}

pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CodecError> {
    let (value, used) = bincode::serde::decode_from_slice(bytes, config())?;
    if used != bytes.len() {
        return Err(CodecError::Trailing(bytes.len() - used));
    }
    Ok(value)
}

/// The resolved scenario on the wire: its resolved TOML text inside a versioned envelope.
///
/// The schema uses internally tagged enums (`kind = "cylinder"`), which bincode's serde mode
/// cannot decode; the resolved TOML is the canonical form anyway (it is what the run folder
/// holds), and the receiver re-validates it, so every process works from the same checked file.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct ScenarioEnvelope {
    version: u32,
    toml: String,
}

/// 2: `avoidance.dodge`, `dodge_margin_m` and `dodge_horizon_s` joined the scenario.
/// 3: `planner.ranking`, `planner.shortcut`, `control.accel_limit` and the top-level `profile`.
/// 4: `planner.kind = "leader_follower"` and the `[leader_follower]` section.
/// 5: the uncertainty keys: `sensing.dropout`, `delay_s`, `own_*`, `[links]`, `[wind]`.
/// 6: `planner.replan` and `planner.replan_shift_m`.
const SCENARIO_WIRE_VERSION: u32 = 6;

pub fn encode_scenario(s: &crate::Scenario) -> Result<Vec<u8>, CodecError> {
    encode(&ScenarioEnvelope {
        version: SCENARIO_WIRE_VERSION,
        toml: s.to_toml(),
    })
}

#[derive(Debug, thiserror::Error)]
pub enum ScenarioWireError {
    #[error(transparent)]
    Codec(#[from] CodecError),
    #[error("scenario wire version {0}, expected {SCENARIO_WIRE_VERSION}")]
    Version(u32),
    #[error(transparent)]
    Scenario(#[from] crate::ScenarioError),
}

pub fn decode_scenario(bytes: &[u8]) -> Result<crate::Scenario, ScenarioWireError> {
    let env: ScenarioEnvelope = decode(bytes)?;
    if env.version != SCENARIO_WIRE_VERSION {
        return Err(ScenarioWireError::Version(env.version));
    }
    Ok(crate::scenario::parse(
        &env.toml,
        "<scenario from launcher>",
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_scenarios_round_trip() {
        for (name, _) in crate::scenario::BUILTIN {
            let s = crate::scenario::load(name).expect("builtin loads");
            let back = decode_scenario(&encode_scenario(&s).expect("encodes")).expect("decodes");
            assert_eq!(s, back, "{name}");
        }
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(decode::<crate::Scenario>(&[0xff; 7]).is_err());
    }
}
