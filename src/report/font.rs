//! The embedded font: DejaVu Sans (regular and bold) registered with plotters as
//! "sans-serif", once per process. Its licence is in `licenses/DejaVu-LICENSE.txt`.

use std::sync::OnceLock;

use plotters::style::{register_font, FontStyle};

use super::ReportError;

/// The font family name every picture uses.
pub const FAMILY: &str = "sans-serif";

static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Registers DejaVu Sans as [`FAMILY`] (normal and bold) with plotters; later calls are free.
/// Without it plotters' text fails with `FontUnavailable`, since no system font is used.
pub fn ensure_fonts() -> Result<(), ReportError> {
    let ok = *REGISTERED.get_or_init(|| {
        let regular = register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular()).is_ok();
        let bold = register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold()).is_ok();
        regular && bold
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::FontUnavailable)
    }
}
