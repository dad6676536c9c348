//! Sets `SWARMHUNT_BUILD_ID` and `SWARMHUNT_VERSION` (see `shared/build/build_id.rs`).

include!("../shared/build/build_id.rs");

fn main() {
    emit_build_id(&[
        "agents/src",
        "agents/Cargo.toml",
        "shared/src",
        "shared/Cargo.toml",
    ]);
}
