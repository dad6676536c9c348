fn main() {
    std::process::exit(swarmhunt_launch::cli::main());
}
