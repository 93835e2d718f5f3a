//! The bodies of the `myopilot` commands, one module per command family, and [`run`], which
//! hands a parsed command line ([`crate::cli`]) to its body.

pub mod adapt;
pub mod console;
pub mod demo;
pub mod eval;
pub mod features;
pub mod general;
pub mod myo;
pub mod platform;
pub mod profile;
pub mod session;
pub mod shared;
pub mod train;

use crate::cli::{Cli, Command, LinkCommand, MyoCommand, SimCommand, Ur5Command};
use anyhow::{bail, Result};

/// Runs the command `cli` names (the console when it names none), writing to stdout.
/// `matches`: what clap parsed `cli` from, to tell the console options given on the command
/// line from their defaults.
pub fn run(cli: Cli, matches: &clap::ArgMatches) -> Result<()> {
    // The console options given before any command.
    let top = console::given(matches);
    let mut out = std::io::stdout().lock();
    let Some(command) = cli.command else {
        return console::console(&mut out, &cli.console, &top, |o| demo::demo(o));
    };
    if let (Some(first), false) = (top.first(), matches!(command, Command::Script(_))) {
        bail!(
            "--{first} is an option of the console (the bare `myopilot`) and of `myopilot script`, not of `{}`",
            matches.subcommand_name().unwrap_or("this command")
        );
    }
    match command {
        Command::Demo => demo::demo(&mut out),
        Command::Script(mut args) => {
            // `myopilot --keymap F script FILE` runs the script with that keymap, as
            // `myopilot script FILE --keymap F` does.
            if let Some(own) = matches.subcommand_matches("script") {
                args.console = console::script_options(matches, own)?;
            }
            console::script(&mut out, &args)
        }
        Command::Session(c) => session::session(&mut out, &c),
        Command::Import(c) => session::import(&mut out, &c),
        Command::Export(c) => session::export(&mut out, &c),
        Command::Features(args) => features::features(&mut out, &args),
        Command::Train(args) => train::train(&mut out, &args),
        Command::Eval(args) => eval::eval(&mut out, &args),
        Command::Sim(SimCommand::Heli(args)) => platform::sim_heli(&mut out, &args),
        Command::Sim(SimCommand::Ur5(args)) => platform::sim_ur5(&mut out, &args),
        Command::HeliSim(args) => platform::heli_sim(&mut out, &args),
        Command::Ur5(Ur5Command::Fk(args)) => platform::ur5_fk(&mut out, &args),
        Command::Link(LinkCommand::Frame(args)) => platform::link_frame(&mut out, &args),
        Command::Link(LinkCommand::Monitor(args)) => platform::link_monitor(&mut out, &args),
        Command::Profile(c) => profile::profile(&mut out, &c),
        Command::Devices(args) => myo::devices(&mut out, &args),
        Command::Record(args) => myo::record_command(&mut out, &args),
        Command::Myo(MyoCommand::Decode(args)) => myo::decode(&mut out, &args),
    }
}
