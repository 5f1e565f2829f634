//! The `matmap` command line: argument parsing and wiring of the library crates only.

mod cli;

use std::process::ExitCode;

use clap::Parser;

/// A closed stdout (`matmap … | head`) ends the process as it ends `cat`: by the default action of
/// SIGPIPE, silently, instead of a panic on the failed print (Rust ignores SIGPIPE by default).
fn quiet_on_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: sets a signal's disposition to its default before any other thread exists; no
    // handler of ours runs.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One clear error, with its causes, and a non-zero exit.
            let mut shown = e.to_string();
            eprintln!("error: {shown}");
            for cause in e.chain().skip(1) {
                // Typed errors often print their source inline (`path: reason`); say it once.
                let text = cause.to_string();
                if !shown.contains(&text) {
                    eprintln!("  caused by: {text}");
                    shown = text;
                }
            }
            ExitCode::FAILURE
        }
    }
}
