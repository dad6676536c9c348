use clap::Parser;

fn main() {
    let args = swarmhunt_world::process::WorldArgs::parse();
    std::process::exit(swarmhunt_world::process::run_main(args));
}
