//! A closed standard output ends an offline command quietly (as it ends
//! `cat`), not with a panic: `pulsar-nav demo | head -1`.
//!
//! The pipe's reading end is closed before the command starts, so its first
//! write meets a closed pipe whatever the machine's speed. (Closing it after
//! one line raced: a fast run wrote its whole table into the pipe's buffer
//! first and ended with status 0.)

use std::io::Read;
use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};

#[test]
fn demo_into_a_closed_pipe_ends_by_sigpipe_without_a_panic() {
    let dir = std::env::temp_dir().join(format!("pulsar_nav_broken_pipe_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let mut command = Command::new(env!("CARGO_BIN_EXE_pulsar-nav"));
    command
        .args(["demo", "--out"])
        .arg(dir.join("out"))
        .current_dir(&dir)
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped());
    let mut child = command.spawn().unwrap();
    drop(command);
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let status = child.wait().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(status.signal(), Some(SIGPIPE), "{status:?}; {stderr}");
}

/// SIGPIPE's number on Linux (x86-64 and aarch64 alike).
const SIGPIPE: i32 = 13;
