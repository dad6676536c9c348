use clap::Parser;

fn main() {
    let args = swarmhunt_agents::coordinator_process::CoordinatorArgs::parse();
    std::process::exit(swarmhunt_agents::coordinator_process::coordinator_main(
        args,
    ));
}
