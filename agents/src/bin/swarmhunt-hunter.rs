use clap::Parser;

fn main() {
    let args = swarmhunt_agents::hunter_process::HunterArgs::parse();
    std::process::exit(swarmhunt_agents::hunter_process::hunter_main(args));
}
