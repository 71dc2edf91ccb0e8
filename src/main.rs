use clap::Parser;

/// jemalloc, not glibc's malloc: freed memory goes back to the system after
/// its decay time, so the node's RSS stays flat across bursts (a silent
/// source's buffered window, a dead reader's unacknowledged samples).
#[cfg(all(target_os = "linux", not(target_env = "msvc")))]
#[global_allocator]
static ALLOCATOR: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

fn main() {
    let cli = pulsar_nav::cli::Cli::parse();
    #[cfg(target_os = "linux")]
    if cli.command.ends_on_closed_stdout() {
        // The Rust runtime ignores SIGPIPE, so a write to a closed pipe
        // fails and `println!` panics; the default action ends the process
        // as a closed pipe ends any Unix filter. Set before any thread
        // starts, with a handler value (SIG_DFL) libc defines.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    if let Err(e) = pulsar_nav::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
