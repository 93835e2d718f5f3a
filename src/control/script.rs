//! Control scripts: timed gestures and forearm attitudes that drive a platform without an
//! armband (`myopilot sim heli --script FILE`, `sim ur5`), for step responses and demos.
//!
//! One step per line, `#` starts a comment, times in seconds from the start, non-decreasing:
//! ```text
//! 1.0  waveOut            # a recognised gesture (EPN names: waveIn waveOut fist open pinch)
//! 12.0 imu 0 20 0         # the forearm's roll, pitch, yaw in degrees from then on
//! 20.0 stop               # the recognition stream stops (the watchdog must act)
//! 22.0 resume             # …and comes back
//! 40.0 end                # the run ends here
//! ```

use super::attitude::Attitude;
use crate::gesture::Gesture;
use std::path::Path;

/// One timed input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScriptEvent {
    /// A recognised gesture.
    Gesture(Gesture),
    /// The forearm's attitude from now on.
    Attitude(Attitude),
    /// Recognition outputs stop.
    Stop,
    /// Recognition outputs resume.
    Resume,
    /// The end of the run.
    End,
}

/// A parsed script.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlScript {
    /// (time in seconds, event), in time order.
    pub steps: Vec<(f64, ScriptEvent)>,
    /// The run's length: the `end` step, or 10 s after the last step.
    pub duration_s: f64,
}

/// `:LINE` for a 1-based line, nothing for 0 (no line applies): the location part of a
/// `file:line: message` error, shared by the console's script runner.
pub(crate) fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// A script line that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{path}{}: {message}", at_line(*.line))]
pub struct ScriptError {
    /// The file.
    pub path: String,
    /// 1-based line; 0 when no line applies (the file could not be read), and none is shown.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl ControlScript {
    /// Read and parse a script file.
    pub fn load(path: &Path) -> Result<ControlScript, ScriptError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScriptError {
            path: path.display().to_string(),
            line: 0,
            message: e.to_string(),
        })?;
        ControlScript::parse(&text, &path.display().to_string())
    }

    /// Parse script text; `name` is used in errors.
    pub fn parse(text: &str, name: &str) -> Result<ControlScript, ScriptError> {
        let mut steps = Vec::new();
        let mut end = None;
        let mut last_t = 0.0;
        for (i, raw) in text.lines().enumerate() {
            let err = |message: String| ScriptError {
                path: name.to_string(),
                line: i + 1,
                message,
            };
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            if end.is_some() {
                return Err(err("steps after `end`".into()));
            }
            let mut words = line.split_whitespace();
            let t_word = words.next().unwrap_or("");
            let t: f64 = match t_word.parse::<f64>() {
                Ok(t) if t.is_finite() && (0.0..=86_400.0).contains(&t) => t,
                _ => {
                    return Err(err(format!(
                        "`{t_word}` is not a time in seconds (0..86400)"
                    )))
                }
            };
            if t < last_t {
                return Err(err(format!(
                    "time {t} s is before the previous step ({last_t} s)"
                )));
            }
            last_t = t;
            let what = words
                .next()
                .ok_or_else(|| err("a time needs a step after it".into()))?;
            let rest: Vec<&str> = words.collect();
            let event = match what {
                "imu" => {
                    let v: Vec<f64> = rest
                        .iter()
                        .map(|w| w.parse::<f64>().ok().filter(|v| v.is_finite()))
                        .collect::<Option<Vec<f64>>>()
                        .filter(|v| v.len() == 3)
                        .ok_or_else(|| err("`imu` takes roll pitch yaw in degrees".into()))?;
                    ScriptEvent::Attitude(Attitude {
                        roll_deg: v[0],
                        pitch_deg: v[1],
                        yaw_deg: v[2],
                    })
                }
                "stop" => ScriptEvent::Stop,
                "resume" => ScriptEvent::Resume,
                "end" => {
                    end = Some(t);
                    ScriptEvent::End
                }
                name => match name.parse::<Gesture>() {
                    Ok(g) => ScriptEvent::Gesture(g),
                    Err(_) => {
                        return Err(err(format!(
                            "unknown step `{name}` (gestures: waveIn waveOut fist open pinch \
                             noGesture; or imu, stop, resume, end)"
                        )))
                    }
                },
            };
            if !rest.is_empty() && !matches!(event, ScriptEvent::Attitude(_)) {
                return Err(err(format!("`{what}` takes no arguments")));
            }
            steps.push((t, event));
        }
        if steps.is_empty() {
            return Err(ScriptError {
                path: name.to_string(),
                line: 0,
                message: "no steps: a flight names at least one (e.g. `1 waveOut`, `10 end`)"
                    .into(),
            });
        }
        Ok(ControlScript {
            duration_s: end.unwrap_or(last_t + 10.0),
            steps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_steps_and_names_bad_lines() {
        let s = ControlScript::parse(
            "# demo\n1 waveOut\n2.5 imu 1 2 3 # raised\n3 stop\n4 resume\n9 end\n",
            "s",
        )
        .unwrap();
        assert_eq!(s.steps.len(), 5);
        assert_eq!(s.duration_s, 9.0);
        assert_eq!(s.steps[0], (1.0, ScriptEvent::Gesture(Gesture::WaveOut)));
        for (text, needle) in [
            ("1 wave\n", "s:1: unknown step `wave`"),
            ("\n2 fist\n1 open\n", "s:3: time 1 s is before"),
            ("x fist\n", "not a time"),
            ("NaN fist\n", "not a time"),
            ("1 imu 1 2\n", "roll pitch yaw"),
            ("1 fist now\n", "takes no arguments"),
            ("1 end\n2 fist\n", "after `end`"),
            ("1\n", "needs a step"),
        ] {
            let e = ControlScript::parse(text, "s").unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
        let e = ControlScript::load(Path::new("/nope.flight"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/nope.flight: "), "{e}");
        assert!(!e.contains(":0:"), "{e}");
    }
}
