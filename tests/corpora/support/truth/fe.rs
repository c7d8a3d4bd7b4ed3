//! The development corpus's own finite elements: shares no code with the fitting path (which solves the exact dynamic
//! stiffness model) nor with `physics::beam::fem`.
//!
//! Two-node beam elements: cubic Hermite (Euler–Bernoulli) or the interdependent-interpolation Timoshenko element
//! (exact in statics), consistent mass (with rotary inertia for Timoshenko) and consistent Winkler matrices from a
//! 5-point Gauss rule, a mesh with nodes at every breakpoint (clamp segments, mouth, cavity ends, masses, sensor,
//! impact). Effects the fitting library can only hypothesise are built in directly: a base (machine) degree of
//! freedom that the Winkler foundation (or the rigid clamp) is attached to, point masses, a mouth spring, a bored
//! section. Eigen solution by the Cholesky factor of K (C = L⁻¹ M L⁻ᵀ, λ = 1/μ), which keeps the lowest modes at
//! full relative accuracy.

use nalgebra::{DMatrix, DVector, Matrix4};

/// Gauss–Legendre 5-point rule on [0, 1].
const GL5: [(f64, f64); 5] = [
    (0.046_910_077_030_668, 0.118_463_442_528_094_5),
    (0.230_765_344_947_158_5, 0.239_314_335_249_683_2),
    (0.5, 0.284_444_444_444_444_4),
    (0.769_234_655_052_841_5, 0.239_314_335_249_683_2),
    (0.953_089_922_969_332, 0.118_463_442_528_094_5),
];

/// How the truth bar is held.
#[derive(Debug, Clone, PartialEq)]
pub enum TruthClamp {
    /// Winkler bushing: (length [m], modulus [N/m²]) from the mouth inward.
    Winkler(Vec<(f64, f64)>),
    /// Ideal clamp at the mouth.
    Rigid,
}

/// A bar with every effect the corpus can conceal.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthBar {
    pub overhang_m: f64,
    pub diameter_m: f64,
    pub area_m2: f64,
    pub second_moment_m4: f64,
    pub youngs_modulus_pa: f64,
    pub density_kg_m3: f64,
    pub poisson_ratio: f64,
    pub shear_coefficient: f64,
    pub timoshenko: bool,
    pub clamp: TruthClamp,
    /// (distance from the tip [m], mass [kg], rotary inertia [kg·m²]).
    pub masses: Vec<(f64, f64, f64)>,
    /// Rotational spring at the mouth [N·m/rad] (with a rigid clamp: the mouth is pinned to it).
    pub mouth_spring_n_m_rad: Option<f64>,
    /// Bore: inner diameter, start from the tip, length [m]; the section loses the hole (A, I of a circle) beyond the
    /// coolant hole it enlarges.
    pub bore: Option<(f64, f64, f64)>,
    /// A hole along the whole bar, already taken out of `area_m2` and `second_moment_m4` [m] (0: none).
    pub coolant_hole_m: f64,
    /// Base (machine) mass [kg] and spring [N/m] carrying the clamp.
    pub base: Option<(f64, f64)>,
}

/// Mass-normalised modes of the truth model at the sensor and impact points.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthModes {
    pub frequency_hz: Vec<f64>,
    pub at_sensor: Vec<f64>,
    pub at_impact: Vec<f64>,
    /// Fraction of each mode's strain energy in the base spring (0 without a base).
    pub base_energy: Vec<f64>,
}

impl TruthBar {
    fn clamp_length(&self) -> f64 {
        match &self.clamp {
            TruthClamp::Winkler(s) => s.iter().map(|x| x.0).sum(),
            TruthClamp::Rigid => 0.0,
        }
    }

    /// z of the tip (z = 0 at the back end, or at the mouth for a rigid clamp).
    pub fn tip_z(&self) -> f64 {
        self.clamp_length() + self.overhang_m
    }

    fn foundation_at(&self, z: f64) -> f64 {
        if let TruthClamp::Winkler(segs) = &self.clamp {
            // segments listed from the mouth (z = L2) inward
            let mut hi = self.clamp_length();
            for (len, k) in segs {
                if z >= hi - len && z < hi {
                    return *k;
                }
                hi -= len;
            }
        }
        0.0
    }

    fn section_at(&self, z: f64) -> (f64, f64) {
        if let Some((di, start, len)) = self.bore {
            let d_tip = self.tip_z() - z;
            if d_tip > start && d_tip < start + len {
                let d0 = self.coolant_hole_m;
                let a = std::f64::consts::PI / 4.0 * (di * di - d0 * d0);
                let i = std::f64::consts::PI / 64.0 * (di.powi(4) - d0.powi(4));
                return (self.area_m2 - a, self.second_moment_m4 - i);
            }
        }
        (self.area_m2, self.second_moment_m4)
    }
}

fn element(bar: &TruthBar, a: f64, i: f64, k_f: f64, l: f64) -> (Matrix4<f64>, Matrix4<f64>, Matrix4<f64>) {
    let e = bar.youngs_modulus_pa;
    let g = e / (2.0 * (1.0 + bar.poisson_ratio));
    let ei = e * i;
    let phi = if bar.timoshenko { 12.0 * ei / (bar.shear_coefficient * g * a * l * l) } else { 0.0 };
    let c = ei / ((1.0 + phi) * l * l * l);
    let l2 = l * l;
    #[rustfmt::skip]
    let k = Matrix4::new(
        12.0 * c, 6.0 * l * c, -12.0 * c, 6.0 * l * c,
        6.0 * l * c, (4.0 + phi) * l2 * c, -6.0 * l * c, (2.0 - phi) * l2 * c,
        -12.0 * c, -6.0 * l * c, 12.0 * c, -6.0 * l * c,
        6.0 * l * c, (2.0 - phi) * l2 * c, -6.0 * l * c, (4.0 + phi) * l2 * c,
    );
    let rho_a = bar.density_kg_m3 * a;
    let rho_i = if bar.timoshenko { bar.density_kg_m3 * i } else { 0.0 };
    let mut m = Matrix4::zeros();
    let mut kf = Matrix4::zeros();
    let s = 1.0 / (1.0 + phi);
    for (x, w) in GL5 {
        let (x2, x3) = (x * x, x * x * x);
        let nw = [
            s * (2.0 * x3 - 3.0 * x2 - phi * x + 1.0 + phi),
            s * l * (x3 - (2.0 + 0.5 * phi) * x2 + (1.0 + 0.5 * phi) * x),
            -s * (2.0 * x3 - 3.0 * x2 - phi * x),
            s * l * (x3 - (1.0 - 0.5 * phi) * x2 - 0.5 * phi * x),
        ];
        let nt = [
            s * 6.0 / l * (x2 - x),
            s * (3.0 * x2 - (4.0 + phi) * x + 1.0 + phi),
            -s * 6.0 / l * (x2 - x),
            s * (3.0 * x2 - (2.0 - phi) * x),
        ];
        for r in 0..4 {
            for q in 0..4 {
                m[(r, q)] += w * l * (rho_a * nw[r] * nw[q] + rho_i * nt[r] * nt[q]);
                kf[(r, q)] += w * l * k_f * nw[r] * nw[q];
            }
        }
    }
    // ∫ N_w dx (foundation coupling to a moving base)
    let mut nsum = Matrix4::zeros();
    for (x, w) in GL5 {
        let (x2, x3) = (x * x, x * x * x);
        let nw = [
            s * (2.0 * x3 - 3.0 * x2 - phi * x + 1.0 + phi),
            s * l * (x3 - (2.0 + 0.5 * phi) * x2 + (1.0 + 0.5 * phi) * x),
            -s * (2.0 * x3 - 3.0 * x2 - phi * x),
            s * l * (x3 - (1.0 - 0.5 * phi) * x2 - 0.5 * phi * x),
        ];
        for r in 0..4 {
            nsum[(r, 0)] += w * l * k_f * nw[r];
        }
    }
    (k + kf, m, nsum)
}

/// [`solve`] on `elements` and 2 × `elements` with Richardson extrapolation of the frequencies (the Timoshenko
/// element with consistent rotary inertia converges as h²: f ≈ f_2n + (f_2n − f_n)/3; the Hermite element is
/// already converged, its correction is ~1e-8). Shapes are taken from the finer mesh.
pub fn solve_extrapolated(
    bar: &TruthBar,
    elements: usize,
    max_hz: f64,
    max_modes: usize,
    sensor_from_tip_m: f64,
    impact_from_tip_m: f64,
) -> Result<TruthModes, String> {
    let coarse = solve(bar, elements, 1.2 * max_hz, max_modes + 2, sensor_from_tip_m, impact_from_tip_m)?;
    let mut fine = solve(bar, 2 * elements, max_hz, max_modes, sensor_from_tip_m, impact_from_tip_m)?;
    if bar.timoshenko {
        for (k, f) in fine.frequency_hz.iter_mut().enumerate() {
            if let Some(c) = coarse.frequency_hz.get(k) {
                *f += (*f - c) / 3.0;
            }
        }
    }
    Ok(fine)
}

/// Solve the truth bar: every mode below `max_hz` (at most `max_modes`), Φ at the sensor and the impact point.
pub fn solve(
    bar: &TruthBar,
    elements: usize,
    max_hz: f64,
    max_modes: usize,
    sensor_from_tip_m: f64,
    impact_from_tip_m: f64,
) -> Result<TruthModes, String> {
    let tip = bar.tip_z();
    let mut cuts = vec![0.0, tip, tip - sensor_from_tip_m, tip - impact_from_tip_m];
    if let TruthClamp::Winkler(segs) = &bar.clamp {
        let mut z = bar.clamp_length();
        cuts.push(z);
        for (len, _) in segs {
            z -= len;
            cuts.push(z.max(0.0));
        }
    }
    for (d, _, _) in &bar.masses {
        cuts.push(tip - d);
    }
    if let Some((_, start, len)) = bar.bore {
        cuts.push(tip - start);
        cuts.push((tip - start - len).max(0.0));
    }
    cuts.retain(|z| z.is_finite() && *z >= 0.0 && *z <= tip);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * tip);
    let mut nodes = vec![0.0];
    for w in cuts.windows(2) {
        let n = (((w[1] - w[0]) / tip) * elements as f64).ceil().max(1.0) as usize;
        for e in 0..n {
            nodes.push(w[0] + (w[1] - w[0]) * (e + 1) as f64 / n as f64);
        }
    }
    let nn = nodes.len();
    let base_dof = bar.base.map(|_| 2 * nn);
    let ndof = 2 * nn + usize::from(base_dof.is_some());
    let mut k = DMatrix::<f64>::zeros(ndof, ndof);
    let mut m = DMatrix::<f64>::zeros(ndof, ndof);
    for e in 0..nn - 1 {
        let (z0, z1) = (nodes[e], nodes[e + 1]);
        let mid = 0.5 * (z0 + z1);
        let (a, i) = bar.section_at(mid);
        let kf = bar.foundation_at(mid);
        let (ke, me, ns) = element(bar, a, i, kf, z1 - z0);
        for r in 0..4 {
            for q in 0..4 {
                k[(2 * e + r, 2 * e + q)] += ke[(r, q)];
                m[(2 * e + r, 2 * e + q)] += me[(r, q)];
            }
        }
        if let Some(b) = base_dof
            && kf > 0.0
        {
            // foundation force k (w − u_b): couples the element's w-field with the base translation
            for r in 0..4 {
                k[(2 * e + r, b)] -= ns[(r, 0)];
                k[(b, 2 * e + r)] -= ns[(r, 0)];
            }
            k[(b, b)] += kf * (z1 - z0);
        }
    }
    let node_at = |z: f64| -> usize {
        nodes.iter().enumerate().min_by(|x, y| (x.1 - z).abs().total_cmp(&(y.1 - z).abs())).map_or(0, |(i, _)| i)
    };
    for (d, mass, j) in &bar.masses {
        let n = node_at(tip - d);
        m[(2 * n, 2 * n)] += mass;
        m[(2 * n + 1, 2 * n + 1)] += j;
    }
    let mut fixed = vec![false; ndof];
    match &bar.clamp {
        TruthClamp::Winkler(_) => {
            if let Some(kr) = bar.mouth_spring_n_m_rad {
                let n = node_at(bar.clamp_length());
                k[(2 * n + 1, 2 * n + 1)] += kr;
            }
        }
        TruthClamp::Rigid => {
            match bar.mouth_spring_n_m_rad {
                Some(kr) => k[(1, 1)] += kr,
                None => fixed[1] = true,
            }
            match base_dof {
                // the clamped end moves with the base: tie w(0) to u_b by using u_b's row for it
                Some(_) => {}
                None => fixed[0] = true,
            }
        }
    }
    if let (Some(b), Some((mb, kb))) = (base_dof, bar.base) {
        m[(b, b)] += mb;
        k[(b, b)] += kb;
        if bar.clamp == TruthClamp::Rigid {
            // w(0) ≡ u_b: fold the w0 row/column into the base DOF
            for q in 0..ndof {
                let (kv, mv) = (k[(0, q)], m[(0, q)]);
                k[(b, q)] += kv;
                m[(b, q)] += mv;
            }
            for q in 0..ndof {
                let (kv, mv) = (k[(q, 0)], m[(q, 0)]);
                k[(q, b)] += kv;
                m[(q, b)] += mv;
            }
            fixed[0] = true;
        }
    }
    let keep: Vec<usize> = (0..ndof).filter(|&i| !fixed[i]).collect();
    let n = keep.len();
    let kr = DMatrix::from_fn(n, n, |i, j| k[(keep[i], keep[j])]);
    let mr = DMatrix::from_fn(n, n, |i, j| m[(keep[i], keep[j])]);
    let chol = kr.cholesky().ok_or("truth FE: K is not positive definite (bar not held)")?;
    let l = chol.l();
    let a = l.solve_lower_triangular(&mr).ok_or("truth FE: triangular solve")?;
    let c = l.solve_lower_triangular(&a.transpose()).ok_or("truth FE: triangular solve")?;
    let c = (&c + c.transpose()) * 0.5;
    let eig = c.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
    let pos = |dof: usize| keep.iter().position(|&g| g == dof);
    let (ds, di) = (2 * node_at(tip - sensor_from_tip_m), 2 * node_at(tip - impact_from_tip_m));
    let dof_value = |phi: &DVector<f64>, dof: usize| -> f64 {
        match pos(dof) {
            Some(p) => phi[p],
            // w(0) of a rigid clamp on a base is the base DOF
            None if dof == 0 => base_dof.and_then(pos).map_or(0.0, |p| phi[p]),
            None => 0.0,
        }
    };
    let mut out = TruthModes { frequency_hz: vec![], at_sensor: vec![], at_impact: vec![], base_energy: vec![] };
    let lt = l.transpose();
    for &idx in order.iter().take(max_modes) {
        let mu = eig.eigenvalues[idx];
        if mu <= 0.0 {
            return Err("truth FE: non-positive eigenvalue".into());
        }
        let f = (1.0 / mu).sqrt() / (2.0 * std::f64::consts::PI);
        if f > max_hz {
            break;
        }
        let v: DVector<f64> = eig.eigenvectors.column(idx).into_owned();
        let phi = lt.solve_upper_triangular(&v).ok_or("truth FE: back substitution")?;
        let gm = phi.dot(&(&mr * &phi));
        let phi = phi / gm.sqrt();
        out.frequency_hz.push(f);
        out.at_sensor.push(dof_value(&phi, ds));
        out.at_impact.push(dof_value(&phi, di));
        let ub = base_dof.and_then(pos).map_or(0.0, |p| phi[p]);
        let kb = bar.base.map_or(0.0, |b| b.1);
        out.base_energy.push(kb * ub * ub * mu);
    }
    Ok(out)
}
