//! The picker overlay's drawing: a pure function of the open picker.

use super::{Picker, PickerKind};
use ratatui::layout::Rect;
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Clear, Paragraph};
use ratatui::Frame;

/// Draw the open picker `p` as an overlay centred on `body`: its entries (scrolled to keep the
/// highlight in view) and the keys.
pub(crate) fn draw(p: &Picker, frame: &mut Frame, body: Rect) {
    let w = body.width.min(60);
    let h = body.height.min(p.items.len() as u16 + 4).max(5);
    let area = Rect::new(
        body.x + (body.width - w) / 2,
        body.y + (body.height - h) / 2,
        w,
        h,
    );
    frame.render_widget(Clear, area);
    let title = match p.kind {
        PickerKind::Profile => " pick a profile ",
        PickerKind::Session => " pick a session to replay, or the practice armband ",
        PickerKind::Port => " pick the radio's serial port ",
        PickerKind::Gesture => " what was the last gesture, really? ",
        PickerKind::Armband => " pick the armband ",
    };
    let rows = h.saturating_sub(4) as usize;
    let first = p.selected.saturating_sub(rows.saturating_sub(1));
    let mut lines: Vec<Line> = p
        .items
        .iter()
        .enumerate()
        .skip(first)
        .take(rows.max(1))
        .map(|(i, (label, _))| {
            let style = if i == p.selected {
                Style::new().add_modifier(Modifier::REVERSED)
            } else {
                Style::new()
            };
            Line::styled(format!(" {label} "), style)
        })
        .collect();
    lines.push(Line::from(""));
    lines.push(Line::from("up/down choose · enter use · esc close"));
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(title)),
        area,
    );
}
