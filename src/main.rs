use clap::Parser;

/// jemalloc, not glibc's malloc: freed memory goes back to the system after
/// its decay time, so the node's RSS stays flat across bursts (a silent
/// source's buffered window, a dead reader's unacknowledged samples).
#[cfg(all(target_os = "linux", not(target_env = "msvc")))]
#[global_allocator]
static ALLOCATOR: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

fn main() {
    let cli = pulsar_nav::cli::Cli::parse();
    if let Err(e) = pulsar_nav::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
