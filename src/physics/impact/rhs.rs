//! The right-hand side of the contact phase of the impact-damper bar: modal bar equations loaded by the ball
//! reactions, ball translation and spin under normal (contact law) and regularised Coulomb friction forces, and
//! the power integrals of the energy ledger. Separate from the event-driven driver [`super::sim`], which only
//! integrates it; it is pure physics of one instant.

use super::free::cavity;
use super::{Excitation, ImpactSystem};

/// tanh to within 4e-16 absolute (all the friction force needs), at a third of libm's cost: libm's `tanh` goes
/// through `expm1` for full relative accuracy near zero and took a third of the whole solver's time (perf, small-gap
/// map cell). Beyond |x| = 19.1, tanh(x) rounds to ±1.
#[inline]
pub(crate) fn tanh_fast(x: f64) -> f64 {
    if x.abs() >= 19.1 {
        return x.signum();
    }
    let e = (2.0 * x).exp();
    (e - 1.0) / (e + 1.0)
}

/// Right-hand side of the contact phase: y = [q, q̇, (x, y, ẋ, ẏ, ω) per touching ball, W, D_modal, D_contact, D_fric].
pub(super) fn contact_rhs(
    sys: &ImpactSystem,
    exc: &Excitation,
    active: &[usize],
    v_app: &[f64],
    t: f64,
    y: &[f64],
    dy: &mut [f64],
) {
    let nq = sys.n_q();
    let (q, qd) = (&y[..nq], &y[nq..2 * nq]);
    let f_tip = exc.force(t);
    // bar equations first (external force, damping, stiffness); ball reactions are subtracted below
    let mut p_ext = 0.0;
    let mut p_damp = 0.0;
    for (i, m) in sys.modes.iter().enumerate() {
        let w2 = m.omega_rad_s * m.omega_rad_s;
        let cd = 2.0 * m.damping_ratio * m.omega_rad_s;
        for (d, f) in f_tip.iter().enumerate() {
            let k = 2 * i + d;
            dy[k] = qd[k];
            dy[nq + k] = m.phi_tip * f - cd * qd[k] - w2 * q[k];
            p_ext += f * m.phi_tip * qd[k];
            p_damp += cd * qd[k] * qd[k];
        }
    }
    let (mut p_contact, mut p_fric) = (0.0, 0.0);
    let c = sys.free_travel_m;
    let mu = sys.friction.coefficient;
    let v_reg = sys.friction.regularisation_speed_m_s;
    for (s, &j) in active.iter().enumerate() {
        let ball = &sys.balls[j];
        let o = 2 * nq + 5 * s;
        let (bx, by, bvx, bvy, w) = (y[o], y[o + 1], y[o + 2], y[o + 3], y[o + 4]);
        let (cv, cvd) = cavity(&ball.phi, q, qd);
        let (rx, ry) = (bx - cv[0], by - cv[1]);
        let rho = (rx * rx + ry * ry).sqrt();
        let (mut fx, mut fy, mut torque) = (0.0, 0.0, 0.0);
        if rho > c {
            let (nx, ny) = (rx / rho, ry / rho);
            let (tx, ty) = (-ny, nx);
            let (rvx, rvy) = (bvx - cvd[0], bvy - cvd[1]);
            let delta = rho - c;
            let delta_dot = rvx * nx + rvy * ny;
            let vt = rvx * tx + rvy * ty + w * ball.radius_m;
            let (fn_, fel) = sys.law.force(sys.hertz_constant, delta, delta_dot, v_app[s]);
            let ft = if mu > 0.0 { -mu * fn_ * tanh_fast(vt / v_reg) } else { 0.0 };
            fx = -fn_ * nx + ft * tx;
            fy = -fn_ * ny + ft * ty;
            torque = ball.radius_m * ft;
            p_contact += (fn_ - fel) * delta_dot;
            p_fric -= ft * vt;
            // reaction on the bar through Φ_i(z_j)
            for (i, p) in ball.phi.iter().enumerate() {
                dy[nq + 2 * i] -= p * fx;
                dy[nq + 2 * i + 1] -= p * fy;
            }
        }
        dy[o] = bvx;
        dy[o + 1] = bvy;
        dy[o + 2] = fx / ball.mass_kg + sys.gravity_m_s2[0];
        dy[o + 3] = fy / ball.mass_kg + sys.gravity_m_s2[1];
        dy[o + 4] = torque / ball.inertia_kg_m2;
    }
    let n = y.len();
    dy[n - 4] = p_ext;
    dy[n - 3] = p_damp;
    dy[n - 2] = p_contact;
    dy[n - 1] = p_fric;
}
