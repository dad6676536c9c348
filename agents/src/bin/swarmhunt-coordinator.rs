use clap::Parser;

fn main() {
    let args = swarmhunt_agents::process::CoordinatorArgs::parse();
    std::process::exit(swarmhunt_agents::process::coordinator_main(args));
}
