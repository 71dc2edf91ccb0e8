//! A closed standard output ends an offline command quietly (as it ends
//! `cat`), not with a panic: `pulsar-nav demo | head -1`.

use std::io::{BufRead, BufReader, Read};
use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};

#[test]
fn demo_into_a_pipe_closed_after_one_line_ends_by_sigpipe_without_a_panic() {
    let dir = std::env::temp_dir().join(format!("pulsar_nav_broken_pipe_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_pulsar-nav"))
        .args(["demo", "--out"])
        .arg(dir.join("out"))
        .current_dir(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The reader is dropped here: the demo's next table row meets a closed pipe.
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
