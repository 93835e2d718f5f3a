//! The `myopilot` command line: parse ([`cli`]), run the command ([`commands`]), and turn an
//! error into one line on stderr and a failing exit code.

mod cli;
mod commands;

use std::process::ExitCode;

fn main() -> ExitCode {
    let parsed = <cli::Cli as clap::CommandFactory>::command()
        .try_get_matches()
        .and_then(|m| <cli::Cli as clap::FromArgMatches>::from_arg_matches(&m).map(|cli| (cli, m)));
    let (cli, matches) = match parsed {
        Ok(parsed) => parsed,
        Err(e) => return usage_error(e),
    };
    myopilot::alloc::keep_freed_memory();
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // One thread a job: `eval --train-each` trains users side by side. One model on two
        // threads of this pool was slower still (2026-12-25: 24.6 / 26.7 s against
        // 19.7 / 23.2 s for one user's `train`: docs/experiments.md), though the convolutions
        // split; `--threads` splits the minibatch instead (`hgr::Hyper::threads`). Set before
        // candle starts its pool; nothing else runs yet.
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    // The console logs to a file of its own (commands::console): stderr is its screen.
    match commands::run(cli, &matches) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: what went wrong and where, with its causes.
            eprintln!("myopilot: error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// A command line clap refused: help and version as clap prints them; any other error as one
/// line (what was wrong, the values it takes) and clap's usage exit code, 2.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        _ => {
            let text = e.render().to_string();
            let said: Vec<&str> = text
                .lines()
                .map(str::trim)
                .filter(|l| {
                    !l.is_empty()
                        && !l.starts_with("For more information")
                        && !l.starts_with("Usage:")
                })
                .collect();
            let line = said.join(" ");
            let line = line.strip_prefix("error: ").unwrap_or(&line);
            eprintln!("myopilot: error: {line} (--help lists what it takes)");
            ExitCode::from(2)
        }
    }
}

/// An error and its causes on one line, each cause once: an error whose message already
/// carries its source's (`path: No such file or directory (os error 2)`, with that io error as
/// its `source()`) does not get the source's text appended a second time.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if text.is_empty() || line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// A reader that went away (`myopilot ... | head`) is not an error worth a message.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
