use clap::Parser;

fn main() {
    let args = swarmhunt_agents::process::HunterArgs::parse();
    std::process::exit(swarmhunt_agents::process::hunter_main(args));
}
