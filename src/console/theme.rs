//! The console's styles, shared by every view.

use crate::gesture::Gesture;
use ratatui::style::{Color, Modifier, Style};

/// Styles of the console's views: colours when `color` (NO_COLOR unset), plain emphasis
/// otherwise, so a monochrome terminal still shows what matters.
pub(crate) struct Theme {
    /// Colours on.
    pub(crate) color: bool,
}

impl Theme {
    /// A foreground colour (nothing without colours).
    pub(crate) fn fg(&self, rgb: (u8, u8, u8)) -> Style {
        if self.color {
            Style::new().fg(Color::Rgb(rgb.0, rgb.1, rgb.2))
        } else {
            Style::new()
        }
    }
    /// A gesture's own colour.
    pub(crate) fn gesture(&self, g: Gesture) -> Style {
        self.fg(g.rgb())
    }
    /// What needs the operator now (armed, stopped): red, or reversed bold.
    pub(crate) fn alert(&self) -> Style {
        if self.color {
            Style::new()
                .fg(Color::White)
                .bg(Color::Red)
                .add_modifier(Modifier::BOLD)
        } else {
            Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD)
        }
    }
    /// The title and what is well: green, or bold.
    pub(crate) fn good(&self) -> Style {
        if self.color {
            Style::new()
                .fg(Color::Black)
                .bg(Color::Green)
                .add_modifier(Modifier::BOLD)
        } else {
            Style::new().add_modifier(Modifier::BOLD)
        }
    }
    /// Secondary text: dark grey, or plain.
    pub(crate) fn dim(&self) -> Style {
        if self.color {
            Style::new().fg(Color::DarkGray)
        } else {
            Style::new()
        }
    }
    /// A signal level 0..1: green, yellow above 0.3, red above 0.6.
    pub(crate) fn level(&self, v: f32) -> Style {
        if !self.color {
            return Style::new();
        }
        let c = if v > 0.6 {
            Color::Red
        } else if v > 0.3 {
            Color::Yellow
        } else {
            Color::Green
        };
        Style::new().fg(c)
    }
}

/// A horizontal bar `width` cells wide filled to `value` (0..1, clamped; non-finite: empty), in
/// eighths of a cell.
pub(super) fn bar(value: f64, width: usize) -> String {
    let v = if value.is_finite() {
        value.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let eighths = (v * width as f64 * 8.0).round() as usize;
    let full = eighths / 8;
    let part = eighths % 8;
    let mut s = "█".repeat(full.min(width));
    if full < width {
        const P: [&str; 8] = [" ", "▏", "▎", "▍", "▌", "▋", "▊", "▉"];
        s.push_str(P[part]);
        s.push_str(&" ".repeat(width - full - 1));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_fill_by_eighths_and_clamp() {
        assert_eq!(bar(0.0, 4), "    ");
        assert_eq!(bar(1.0, 4), "████");
        assert_eq!(bar(0.5, 4), "██  ");
        assert_eq!(bar(f64::NAN, 3), "   ");
        assert_eq!(bar(9.0, 2), "██");
        assert_eq!(bar(0.0625, 2).chars().count(), 2);
    }
}
