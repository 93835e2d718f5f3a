//! The command line parses every spelling it takes, old ones included.
use super::*;
use clap::{CommandFactory, FromArgMatches};

fn parse(line: &[&str]) -> Cli {
    let argv = std::iter::once("myopilot").chain(line.iter().copied());
    match Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e) => panic!("{line:?}: {e}"),
    }
}

#[test]
fn the_command_line_is_well_formed() {
    Cli::command().debug_assert();
}

#[test]
fn the_enum_values_keep_their_spellings() {
    let Some(Command::Train(t)) = parse(&[
        "train",
        "--data",
        "u.json",
        "--profile",
        "p",
        "--method",
        "dqn",
        "--head",
        "time-pooled",
        "--replay",
        "balanced",
        "--recognition-timing",
        "spread",
        "--time-point",
        "last",
    ])
    .command
    else {
        panic!("not train");
    };
    assert_eq!(t.hyper.method, Some(Method::Dqn));
    assert_eq!(t.hyper.head, Some(Head::TimePooled));
    assert_eq!(t.hyper.replay, Some(Replay::Balanced));
    assert_eq!(t.hyper.recognition_timing, Some(RewardTiming::Spread));
    assert_eq!(t.time_point, TimePoint::Last);
    let Some(Command::Eval(e)) = parse(&[
        "eval",
        "--profile",
        "p",
        "--data",
        "u.json",
        "--method",
        "supervised",
        "--head",
        "dense",
        "--replay",
        "uniform",
        "--recognition-timing",
        "end",
    ])
    .command
    else {
        panic!("not eval");
    };
    assert_eq!(e.hyper.method, Some(Method::Supervised));
    assert_eq!(e.hyper.head, Some(Head::Dense));
    assert_eq!(e.hyper.replay, Some(Replay::Uniform));
    assert_eq!(e.hyper.recognition_timing, Some(RewardTiming::End));
    assert_eq!(e.time_point, TimePoint::First);
    for (given, channels) in [("emg", ChannelSet::Emg), ("emg-imu", ChannelSet::EmgImu)] {
        let line = ["features", "f.json", "--window", "0", "--channels", given];
        let Some(Command::Features(f)) = parse(&line).command else {
            panic!("not features");
        };
        assert_eq!(f.channels, channels);
    }
    // --split: the short name or the JSON key, in any case.
    for (given, split) in [
        ("sync", Split::Sync),
        ("trainingSamples", Split::Training),
        ("TESTING", Split::Testing),
    ] {
        let line = [
            "profile",
            "sync",
            "--profile",
            "p",
            "--data",
            "u.json",
            "--split",
            given,
        ];
        let Some(Command::Profile(ProfileCommand::Sync { split: s, .. })) = parse(&line).command
        else {
            panic!("not profile sync");
        };
        assert_eq!(s, split);
    }
    for kind in CharKind::EACH {
        let line = ["myo", "decode", "--kind", kind.name(), "00"];
        let Some(Command::Myo(MyoCommand::Decode(d))) = parse(&line).command else {
            panic!("not myo decode");
        };
        assert_eq!(d.kind, kind);
    }
}

#[test]
fn every_radio_command_takes_one_spelling_and_the_old_ones_still() {
    let console = parse(&[
        "--platform",
        "heli-xbee",
        "--port",
        "/dev/x",
        "--baud",
        "57600",
        "--api",
        "2",
        "--tx64",
        "--dest",
        "0013A200",
    ]);
    let r = &console.console.radio;
    assert_eq!((r.port.as_deref(), r.baud), (Some("/dev/x"), Some(57600)));
    assert_eq!(r.framing.api, Some(ApiMode::Escaped));
    assert!(r.framing.tx64);
    assert_eq!(r.framing.dest.as_deref(), Some("0013A200"));
    // heli-sim: --tx64, and the old --frame.
    for (line, frame, tx64) in [
        (vec!["--tx64"], None, true),
        (vec!["--frame", "tx64"], Some(TxFrame::Tx64), false),
        (vec!["--frame", "tx"], Some(TxFrame::Transmit), false),
    ] {
        let mut argv = vec![
            "heli-sim",
            "--port",
            "/dev/x",
            "--api",
            "1",
            "--seconds",
            "2",
        ];
        argv.extend(line);
        let Some(Command::HeliSim(h)) = parse(&argv).command else {
            panic!("not heli-sim");
        };
        assert_eq!(h.radio.framing.api, Some(ApiMode::Api));
        assert_eq!((h.radio.framing.frame, h.radio.framing.tx64), (frame, tx64));
        assert_eq!(h.seconds, Some(2.0));
    }
    // link frame: --api 1|2 [--tx64], and the old --mode api1|api2 --type tx|tx64.
    for (line, api, frame) in [
        (vec!["--api", "2"], ApiMode::Escaped, None),
        (
            vec!["--mode", "api2", "--type", "tx"],
            ApiMode::Escaped,
            Some(TxFrame::Transmit),
        ),
        (
            vec!["--mode", "api1", "--type", "tx64"],
            ApiMode::Api,
            Some(TxFrame::Tx64),
        ),
    ] {
        let mut argv = vec!["link", "frame", "--dest", "FFFF", "--payload", "a"];
        argv.extend(line);
        let Some(Command::Link(LinkCommand::Frame(f))) = parse(&argv).command else {
            panic!("not link frame");
        };
        assert_eq!((f.framing.api, f.framing.frame), (Some(api), frame));
    }
    let Some(Command::Link(LinkCommand::Monitor(m))) = parse(&[
        "link", "monitor", "--port", "/dev/x", "--baud", "9600", "--api", "0",
    ])
    .command
    else {
        panic!("not link monitor");
    };
    assert_eq!(m.radio.framing.api, Some(ApiMode::Transparent));
    // --tx64 and the old --frame say the same thing: once.
    let twice = ["heli-sim", "--port", "/dev/x", "--tx64", "--frame", "tx"];
    assert!(Cli::try_parse_from(std::iter::once("myopilot").chain(twice)).is_err());
}

#[test]
fn console_options_before_script_join_those_after_it() {
    let line = [
        "myopilot",
        "--speed",
        "2",
        "--source",
        "replay",
        "s.jsonl",
        "--tx64",
        "script",
        "f.script",
        "--keymap",
        "k.toml",
        "--platform",
        "ur5-sim",
    ];
    let m = Cli::command().get_matches_from(line);
    let own = m.subcommand_matches("script").expect("script");
    let c = crate::commands::console::script_options(&m, own).expect("merged");
    assert_eq!(c.speed, Some(2.0));
    assert_eq!(c.source, ["replay", "s.jsonl"]);
    assert!(c.radio.framing.tx64);
    assert_eq!(c.keymap, Some(PathBuf::from("k.toml")));
    assert_eq!(c.platform.name, "ur5-sim");
    let cli = Cli::from_arg_matches(&m).expect("cli");
    assert!(matches!(cli.command, Some(Command::Script(_))));
}
