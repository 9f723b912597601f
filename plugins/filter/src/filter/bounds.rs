//! Stage 1 of building a filter: the terminal set's certificate and the bounds along the
//! horizon, tightened by the disturbance tube (see `crate::tube`).

use crate::lqr::Gain;
use crate::settings::{FilterSettings, SettingsError};
use crate::tube::{Tube, box_excursion};
use nalgebra::{SMatrix, SVector};
use safeflight_vehicle::{Input, N_STATES, QuadrotorModel, State, StateIndex};

/// Safety factor on the linear yaw excursion of the terminal law (nonlinear/linear measured 1.48).
const YAW_EXCURSION_FACTOR: f64 = 2.0;

/// Names of the state components, for errors.
pub(super) const COMPONENT: [&str; N_STATES] =
    ["x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r"];

/// The bounds of a filter's QP that do not change from step to step.
pub(super) struct HorizonBounds {
    /// Non-position state bounds at steps `0..=N` (`N = T +` the braking tail), tightened by
    /// the tube (at `N`: S_T).
    pub base_lo: Vec<State>,
    /// Upper counterpart of `base_lo`.
    pub base_hi: Vec<State>,
    /// Input bounds at steps `0..N`, tightened by `|K| s(i)` \[N\].
    pub u_lo: Vec<Input>,
    /// Upper counterpart of `u_lo` \[N\].
    pub u_hi: Vec<Input>,
    /// The terminal law's largest excursion from S_T, per state component.
    pub terminal_excursion: State,
}

/// Certifies the terminal set (when `settings.terminal.certify`) and builds the bounds along
/// the horizon and the braking tail (`settings.tail_steps()`, `tube` as long as both) for the
/// closed loop `phi = A - B K` of the ancillary gain `k`.
pub(super) fn horizon_bounds(
    model: &QuadrotorModel,
    settings: &FilterSettings,
    tube: &Tube,
    phi: &SMatrix<f64, N_STATES, N_STATES>,
    k: &Gain,
) -> Result<HorizonBounds, SettingsError> {
    let n = settings.horizon + settings.tail_steps();
    // Terminal set certificate: excursion of kappa_f from the S_T box (linear model).
    let b = &settings.bounds;
    let ts = &settings.terminal;
    let margin = settings.angle_margin_rad;
    let margins = settings.linearisation_margins();
    let mut h = State::zeros();
    for i in 0..3 {
        h[StateIndex::VEL + i] = ts.speed_mps[i];
        h[StateIndex::RATES + i] = ts.body_rate_radps[i];
    }
    h[StateIndex::ROLL] = ts.tilt_rad[0];
    h[StateIndex::PITCH] = ts.tilt_rad[1];
    let (mut dx, du) = if ts.certify {
        box_excursion(phi, k, &h, 20_000)
    } else {
        // S_T as given: nothing tightened, nothing checked (see `TerminalSetSettings`).
        (State::zeros(), SVector::zeros())
    };
    // The hover linearisation cannot see yaw move under the terminal law (it does, through
    // the Euler kinematics: 1.5x the linear value from the corners of S_T, see the tests);
    // keep a factor of two on it.
    dx[StateIndex::YAW] *= YAW_EXCURSION_FACTOR;
    let u_hover = model.hover_input();
    let pmin = model.params.motor_thrust_min_n;
    let pmax = model.params.motor_thrust_max_n;
    let admissible = |component: &'static str, excursion: f64, limit: f64| {
        if excursion <= limit {
            Ok(())
        } else {
            Err(SettingsError::TerminalSetNotAdmissible { component, excursion, limit })
        }
    };
    admissible("roll", dx[StateIndex::ROLL], b.roll_rad - margin)?;
    admissible("pitch", dx[StateIndex::PITCH], b.pitch_rad - margin)?;
    admissible("yaw", dx[StateIndex::YAW], b.yaw_rad - margin)?;
    admissible("motor thrust", du.amax(), (u_hover[0] - pmin).min(pmax - u_hover[0]))?;
    if let Some(r) = b.body_rate_radps {
        for i in 0..3 {
            admissible(COMPONENT[9 + i], dx[StateIndex::RATES + i], r[i])?;
        }
    }
    if let Some(v) = b.velocity_mps {
        for i in 0..3 {
            admissible(COMPONENT[3 + i], dx[StateIndex::VEL + i], v[i])?;
        }
    }

    // Static (non-position) bounds along the horizon, tightened by the tube.
    let inf = f64::INFINITY;
    let mut base_lo = vec![State::repeat(-inf); n + 1];
    let mut base_hi = vec![State::repeat(inf); n + 1];
    let mut half = vec![State::repeat(inf); n + 1];
    for i in 1..=n {
        let hw = &mut half[i];
        hw[StateIndex::ROLL] = b.roll_rad;
        hw[StateIndex::PITCH] = b.pitch_rad;
        hw[StateIndex::YAW] = b.yaw_rad;
        if let Some(r) = b.body_rate_radps {
            for j in 0..3 {
                hw[StateIndex::RATES + j] = r[j];
            }
        }
        if let Some(v) = b.velocity_mps {
            for j in 0..3 {
                hw[StateIndex::VEL + j] = v[j];
            }
        }
        if i == n {
            for j in 0..3 {
                hw[StateIndex::VEL + j] = hw[StateIndex::VEL + j].min(ts.speed_mps[j]);
                hw[StateIndex::RATES + j] = hw[StateIndex::RATES + j].min(ts.body_rate_radps[j]);
            }
            hw[StateIndex::ROLL] = hw[StateIndex::ROLL].min(ts.tilt_rad[0]);
            hw[StateIndex::PITCH] = hw[StateIndex::PITCH].min(ts.tilt_rad[1]);
            if let Some(y) = ts.yaw_rad {
                hw[StateIndex::YAW] = hw[StateIndex::YAW].min(y);
            }
            hw[StateIndex::YAW] -= dx[StateIndex::YAW];
        }
        for c in 3..N_STATES {
            hw[c] -= margins[c];
        }
        for c in 3..N_STATES {
            if hw[c].is_finite() {
                let s = tube.state[i][c];
                if s >= hw[c] {
                    return Err(SettingsError::TubeTooWide {
                        component: COMPONENT[c],
                        step: i,
                        tightening: s,
                        half_width: hw[c],
                    });
                }
                base_lo[i][c] = -(hw[c] - s);
                base_hi[i][c] = hw[c] - s;
            }
        }
    }
    let mut u_lo = Vec::with_capacity(n);
    let mut u_hi = Vec::with_capacity(n);
    for i in 0..n {
        let ti = tube.input[i];
        if 2.0 * ti.amax() >= pmax - pmin || (u_hover - ti).min() <= pmin || (u_hover + ti).max() >= pmax {
            return Err(SettingsError::TubeTooWide {
                component: "motor thrust",
                step: i,
                tightening: ti.amax(),
                half_width: (u_hover[0] - pmin).min(pmax - u_hover[0]),
            });
        }
        u_lo.push(Input::repeat(pmin) + ti);
        u_hi.push(Input::repeat(pmax) - ti);
    }
    Ok(HorizonBounds { base_lo, base_hi, u_lo, u_hi, terminal_excursion: dx })
}
