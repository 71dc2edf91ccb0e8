use clap::Parser;

fn main() {
    let cli = pulsar_nav::cli::Cli::parse();
    if let Err(e) = pulsar_nav::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
