//! A command whose stdout is closed (`matmap … | head`) ends quietly, as `cat` does: killed by
//! SIGPIPE, with no panic message.

#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};

    // The read end is gone before the command writes anything, so its first print hits EPIPE.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/model/cafn-tiny-64.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["model", "summary", "--config", config, "--json"])
        .stdout(writer)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains("panicked") && stderr.trim().is_empty(), "{stderr}");
    assert_eq!(o.status.signal(), Some(libc::SIGPIPE), "{:?}", o.status);
}
