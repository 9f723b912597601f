//! The backup: the last certified plan, followed by a hover-holding LQR.
//!
//! A certified plan `(x(0..=L), u(0..L))` was checked against C, U and S_T when it was made. If a
//! later step cannot certify anything, the filter applies the plan's next input with the
//! ancillary feedback `u = u(c) - K (x - x(c))` (the tube's assumption), and once the plan is
//! used up, `kappa_f(x) = u_hover - K (x - x_hold)` holding the plan's terminal position and yaw
//! (the hover state the terminal set was certified around). Before any plan exists, the hold
//! point is the first measured position (flagged loudly by the filter).
//!
//! The first step after the plan is the hover thrust about the plan's final state itself,
//! `u_hover - K (x - x(L))`: no torque where the plan ends as planned, so its angles and rates
//! carry on for one step. That is the step a plan shifted by one needs to fill its horizon, and
//! the rest of the plan ended in S_T: with the hold law there instead, a plan ending tilted
//! (the paper's terminal set allows 0.2 rad of roll) gets a torque that levels it within one
//! step and ends at 2-3 rad/s of roll rate, 25 times the terminal rate bound, so neither
//! `u_des` followed by the shifted plan nor the shifted plan itself was a nominal close to a
//! certificate. Measured on the fixture (`replay-filter`): `u_des` certified without a QP on
//! 126 steps instead of 51, the step median 67 us instead of 144 us, the same 498 certified.

use crate::lqr::Gain;
use safeflight_vehicle::{Input, State, StateIndex, wrap_angle};

/// A plan and the index of the plan step that corresponds to the current time.
#[derive(Clone, Debug)]
pub(crate) struct Plan {
    /// Planned inputs `u(0..L)` \[N\].
    pub inputs: Vec<Input>,
    /// Planned states `x(0..=L)`.
    pub states: Vec<State>,
    /// Plan step of the current time.
    pub cursor: usize,
}

impl Plan {
    /// An empty plan that only holds the hover state at `x`'s position and yaw.
    pub(crate) fn hold(x: &State) -> Self {
        Self { inputs: Vec::new(), states: vec![*x], cursor: 0 }
    }

    /// Number of planned inputs.
    pub(crate) fn len(&self) -> usize {
        self.inputs.len()
    }

    /// Moves to the next control step.
    pub(crate) fn advance(&mut self) {
        self.cursor = (self.cursor + 1).min(self.len() + 1);
    }

    /// The hover state held after the plan: final position and yaw, everything else zero.
    pub(crate) fn hold_state(&self) -> State {
        let last = self.states[self.states.len() - 1];
        let mut h = State::zeros();
        h.fixed_rows_mut::<3>(StateIndex::POS).copy_from(&last.fixed_rows::<3>(StateIndex::POS));
        h[StateIndex::YAW] = last[StateIndex::YAW];
        h
    }

    /// The backup input `offset` steps from now at state `x` (unclamped) \[N\].
    pub(crate) fn input(&self, offset: usize, x: &State, k: &Gain, u_hover: &Input) -> Input {
        let idx = self.cursor + offset;
        let (u_ff, x_ref) = if idx < self.len() {
            (self.inputs[idx], self.states[idx])
        } else if idx == self.len() && self.len() > 0 {
            // The first step after the plan: hover thrust about its final state (see above).
            (*u_hover, self.states[idx])
        } else {
            (*u_hover, self.hold_state())
        };
        let mut e = x - x_ref;
        e[StateIndex::YAW] = wrap_angle(e[StateIndex::YAW]);
        u_ff - k * e
    }
}

#[cfg(test)]
mod test {
    use super::*;

    /// A plan of two steps that ends tilted and rolling: its next step is the hover thrust
    /// about that end (no torque where the plan ends as planned), the steps after it the hold.
    #[test]
    fn the_step_after_a_plan_carries_its_end_on_and_the_hold_follows() {
        let u_hover = Input::repeat(0.066);
        let mut end = State::zeros();
        end[StateIndex::ROLL] = 0.2;
        end[StateIndex::ROLL + 3] = 0.05;
        let plan =
            Plan { inputs: vec![u_hover; 2], states: vec![State::zeros(), State::zeros(), end], cursor: 0 };
        let k = Gain::from_fn(|m, c| 0.01 * (1.0 + m as f64) * (1.0 + c as f64));
        assert_eq!(plan.input(2, &end, &k, &u_hover), u_hover);
        let off = end + State::from_element(1e-3);
        assert_eq!(plan.input(2, &off, &k, &u_hover), u_hover - k * State::from_element(1e-3));
        let hold = plan.input(3, &end, &k, &u_hover);
        assert_eq!(hold, u_hover - k * (end - plan.hold_state()));
        assert_ne!(hold, u_hover);
        // Without a plan the hold applies at once.
        let x = end;
        assert_eq!(
            Plan::hold(&x).input(0, &x, &k, &u_hover),
            u_hover - k * (x - Plan::hold(&x).hold_state())
        );
    }
}
