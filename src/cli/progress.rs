//! Progress bars for long steps (stderr; hidden when it is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar labelled `msg`; its length is set from the `(done, total)` updates
/// (a spinner while the total is unknown).
pub fn bar(msg: &str) -> ProgressBar {
    let pb = ProgressBar::new(0);
    pb.set_style(
        ProgressStyle::with_template("{msg:24} [{bar:40}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(msg.to_string());
    pb
}

/// The callback for [`crate::offline::Progress`] that drives `pb`.
pub fn updater(pb: &ProgressBar) -> impl FnMut(u64, u64) + '_ {
    move |done, total| {
        if total > 0 && pb.length() != Some(total) {
            pb.set_length(total);
        }
        pb.set_position(done);
    }
}
