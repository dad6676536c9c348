use clap::Parser;

fn main() {
    let args = swarmhunt_world::world_process::WorldArgs::parse();
    std::process::exit(swarmhunt_world::world_process::run_main(args));
}
