//! One file per figure of the paper.

mod angles;
mod body_rates;
mod inputs;
mod position;
mod proximity;
mod solve_times;
mod time_panel;
mod top_view;
mod velocity;

pub use angles::Angles;
pub use body_rates::BodyRates;
pub use inputs::Inputs;
pub use position::Position3d;
pub use proximity::Proximity;
pub use solve_times::SolveTimes;
pub use top_view::TopView;
pub use velocity::{Plane, Velocity};
