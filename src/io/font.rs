//! The one font every figure and picture draws its text in: DejaVu Sans,
//! embedded in the binary (no system fonts), registered with plotters as
//! "sans-serif".

use plotters::style::FontStyle;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the embedded font as "sans-serif" (once).
pub(crate) fn register_font() {
    FONT.call_once(|| {
        // The embedded font always parses; a failure would only lose text.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}
