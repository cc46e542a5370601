//! Helpers shared by the application-layer tests.
use coalition::app::{Answer, Output};

/// The answers among `out`, in order.
pub fn answers(out: &[Output]) -> Vec<Answer> {
    out.iter()
        .filter_map(|o| match o {
            Output::Answer(a) => Some(a.clone()),
            _ => None,
        })
        .collect()
}
