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
