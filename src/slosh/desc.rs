//! The `[slosh]` table of a scene file: the push and the modal model of the sloshing liquid. The
//! sloshing model owns it ([`super::sequence::check_desc`] checks it, [`super::sequence::SloshPlan`]
//! plans from it); the scene format re-exports it as `scene::desc::SloshDesc`.

use serde::Deserialize;

/// Who pushes the container.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PushKind {
    /// Near-ballistic (bang-bang acceleration).
    Human,
    /// Jerk-limited (minimum-jerk profile), as paper 2's robot.
    Robot,
}

/// `[slosh]`: the push and the modal model of the sloshing liquid.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SloshDesc {
    /// `human` or `robot`.
    pub push: PushKind,
    /// Distance the container moves, metres, |d| ≤ 0.5. Default 0.02 (when `peak_fraction` is
    /// not given).
    pub distance_m: Option<f32>,
    /// In place of `distance_m`: push as hard as this fraction, in (0, 1), of the highest wall
    /// elevation the model allows (its weakly nonlinear limit or the rim, whichever is lower);
    /// the distance follows from the linear response. A person pushes a small pot more gently
    /// than a large one.
    pub peak_fraction: Option<f32>,
    /// Duration of the push, seconds, in (0, 30]. Default 0.15 (human) or 0.6 (robot).
    pub duration_s: Option<f32>,
    /// Direction of the push, degrees from +x, within ±3600. Default 0.
    #[serde(default)]
    pub direction_deg: f32,
    /// Radial modes (m = 1) in the model, 1–12. Default 4.
    #[serde(default = "four_u32")]
    pub modes: u32,
    /// Boundary-layer surface factor c_s, 1 (clean) to 3. Default 1.
    #[serde(default = "one")]
    pub surface_factor: f32,
    /// Push out and back again (paper 2's back-and-forth slide): the container ends where it
    /// started, after twice `duration_s`. Default false.
    #[serde(default)]
    pub back_and_forth: bool,
}

fn four_u32() -> u32 {
    4
}
fn one() -> f32 {
    1.0
}
