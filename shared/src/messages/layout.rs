//! The wire layout of every message, described from the types themselves: its iceoryx2 type
//! name, size, alignment and each field's offset, size and type. A process written in another
//! language (`agents/python`) is checked against this description, so it cannot drift from
//! the Rust structs: `swarmhunt wire --json` prints it.
//!
//! Each entry is built with `offset_of!` and `size_of`, and lists its fields in a pattern that
//! names every field of the struct without `..`: a field added to a message and not here fails
//! to compile, and a moved or resized one changes the description.

use std::mem::{align_of, offset_of, size_of};

use iceoryx2::service::static_config::message_type_details::{TypeDetail, TypeVariant};
use serde::Serialize;

use super::{
    Assignment, Command, Hello, HunterState, Observation, SensedObstacle, SensedUav, TargetMsg,
    TickMsg,
};

/// A field's type as Rust spells it: `u32`, `f64`, `[f64; 3]`, `[SensedUav; 65]`.
pub trait WireType {
    fn wire_type() -> String;
}

macro_rules! scalar {
    ($($t:ty),*) => {$(
        impl WireType for $t {
            fn wire_type() -> String {
                stringify!($t).to_string()
            }
        }
    )*};
}
scalar!(u8, u32, u64, f64);

// A message inside another (the elements of `Observation`'s arrays) is named by its struct.
macro_rules! named {
    ($($t:ident),*) => {$(
        impl WireType for $t {
            fn wire_type() -> String {
                stringify!($t).to_string()
            }
        }
    )*};
}
named!(
    TickMsg,
    SensedUav,
    SensedObstacle,
    Observation,
    TargetMsg,
    HunterState
);
named!(Command, Assignment, Hello);

impl<T: WireType, const N: usize> WireType for [T; N] {
    fn wire_type() -> String {
        format!("[{}; {N}]", T::wire_type())
    }
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FieldLayout {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    #[serde(rename = "type")]
    pub ty: String,
}

/// One message: what iceoryx2 compares when a service is opened (type name, size, alignment)
/// and where each field lies.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MessageLayout {
    /// The Rust struct's name (an element type of another message's array is named by it).
    pub rust: &'static str,
    /// The name iceoryx2 matches on open (`swarmhunt::TickMsg`).
    pub type_name: String,
    pub size: usize,
    pub align: usize,
    pub fields: Vec<FieldLayout>,
}

/// The type of the field `f` selects, as [`WireType`] spells it, and its size.
fn field_of<S, F: WireType>(_select: fn(&S) -> &F) -> (String, usize) {
    (F::wire_type(), size_of::<F>())
}

/// The iceoryx2 type name of `T`, as a service opened with it records it.
pub(crate) fn type_name<T: iceoryx2::prelude::ZeroCopySend>() -> String {
    TypeDetail::new::<T>(TypeVariant::FixedSize)
        .type_name()
        .to_string()
}

macro_rules! layout {
    ($t:ident { $($field:ident),* $(,)? }) => {{
        // Every field, and no `..`: a field added to the struct fails to compile here.
        #[allow(dead_code)]
        fn every_field_is_listed(m: &$t) {
            let $t { $($field: _),* } = m;
        }
        MessageLayout {
            rust: stringify!($t),
            type_name: type_name::<$t>(),
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: vec![$({
                let (ty, size) = field_of(|m: &$t| &m.$field);
                FieldLayout { name: stringify!($field), offset: offset_of!($t, $field), size, ty }
            }),*],
        }
    }};
}

/// Every message of the wire, the element types of their arrays first.
pub fn layouts() -> Vec<MessageLayout> {
    vec![
        layout!(TickMsg {
            tick,
            sim_time_s,
            t_send_ns,
            run_state,
            _pad,
            lost
        }),
        layout!(SensedUav {
            id,
            kind,
            position,
            velocity
        }),
        layout!(SensedObstacle {
            kind,
            _pad,
            center,
            radius_m,
            height_m,
            velocity
        }),
        layout!(Observation {
            tick,
            t_send_ns,
            hunter_id,
            target_visible,
            position,
            velocity,
            attitude,
            thrust_n,
            target_position,
            target_velocity,
            n_uavs,
            n_obstacles,
            uavs,
            obstacles
        }),
        layout!(TargetMsg {
            tick,
            t_send_ns,
            position,
            velocity
        }),
        layout!(HunterState {
            id,
            epoch,
            tick,
            t_send_ns,
            heartbeat,
            position,
            velocity,
            next_waypoint,
            estimate_valid,
            _pad,
            estimate_position,
            estimate_velocity
        }),
        layout!(Command {
            id,
            pid,
            tick,
            t_send_ns,
            roll,
            pitch,
            yaw,
            thrust_n,
            stage_ns,
            tick_delivery_ns,
            obs_delivery_ns,
            assign_delivery_ns,
            recv_ns
        }),
        layout!(Assignment {
            tick,
            t_send_ns,
            epoch,
            go,
            n_hunters,
            target_valid,
            valid,
            target_position,
            target_velocity,
            live,
            hold,
            offsets,
            compute_ns,
            recv_ns
        }),
        layout!(Hello {
            role,
            id,
            pid,
            _pad
        }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The messages have no padding (zerocopy's `IntoBytes` says so at compile time), so the
    /// fields listed cover every byte: none is missing, none overlaps.
    #[test]
    fn the_fields_tile_each_message_without_gaps() {
        for m in layouts() {
            let mut at = 0;
            for f in &m.fields {
                assert_eq!(f.offset, at, "{}.{} lies at {}", m.rust, f.name, f.offset);
                at += f.size;
            }
            assert_eq!(at, m.size, "{}'s fields do not fill it", m.rust);
            assert!(m.type_name.starts_with("swarmhunt::"), "{}", m.type_name);
        }
    }

    #[test]
    fn field_types_are_spelled_as_rust_spells_them() {
        let obs = layouts()
            .into_iter()
            .find(|m| m.rust == "Observation")
            .expect("Observation");
        let ty = |name: &str| {
            obs.fields
                .iter()
                .find(|f| f.name == name)
                .map(|f| f.ty.clone())
        };
        assert_eq!(ty("position").as_deref(), Some("[f64; 3]"));
        assert_eq!(ty("uavs").as_deref(), Some("[SensedUav; 65]"));
        assert_eq!(ty("n_uavs").as_deref(), Some("u32"));
        assert_eq!(obs.type_name, "swarmhunt::Observation");
    }
}
