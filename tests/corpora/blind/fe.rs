//! Planar-bending finite elements of the boring bar in its bushing (independent of the product's code).
//!
//! Coordinates: z [m] from the back end of the bar (z = 0) to the tip (z = `length`); the bushing occupies
//! 0 ≤ z ≤ L2. Each node carries a transverse displacement v [m] and a rotation θ = dv/dz [rad]; DOF 2i is v of
//! node i, 2i+1 its θ. Extra rigid-body DOFs (the machine housing) are appended after the bar's DOFs.
//!
//! Elements: Hermite-cubic Euler–Bernoulli elements, or Timoshenko elements with the interdependent
//! interpolation of Friedman & Kosmatka (1993) (exact static shape functions, shear parameter
//! Φ = 12 EI / (κGA h²), consistent translational and rotary inertia). Winkler foundation [N/m²] uses the same
//! translational shape functions as the element's mass (consistent foundation matrix).

use super::dmath as dm;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Cross-section of one piece of the bar.
#[derive(Clone, Copy, Debug)]
pub struct Section {
    /// bending stiffness EI [N·m²]
    pub ei: f64,
    /// mass per length ρA [kg/m]
    pub rho_a: f64,
    /// rotary inertia per length ρI [kg·m] (used only by Timoshenko elements)
    pub rho_i: f64,
    /// shear stiffness κGA [N] (used only by Timoshenko elements)
    pub kga: f64,
}

/// A rigid body attached at a point: translation mass `m` [kg] whose centre sits `e` [m] axially beyond the node
/// (towards +z), rotary inertia `j` [kg·m²] about the node (must already include m·e² if wanted).
#[derive(Clone, Copy, Debug)]
pub struct RigidMass {
    pub z: f64,
    pub m: f64,
    pub e: f64,
    pub j: f64,
}

/// The machine housing carrying the whole bushing: a rigid body on ground springs. Its translation y [m] is at the
/// mouth (z = `z_pivot`), its rocking α [rad] about the mouth; the foundation pushes on bar − housing.
#[derive(Clone, Copy, Debug)]
pub struct Housing {
    pub mass: f64,
    /// ground spring [N/m]
    pub k_t: f64,
    /// optional rocking: (rotary inertia about the mouth [kg·m²], rocking spring [N·m/rad])
    pub rocking: Option<(f64, f64)>,
    pub z_pivot: f64,
}

/// A full structural model of one configuration.
#[derive(Clone, Debug)]
pub struct BarModel {
    /// total length L2 + L1 [m]
    pub length: f64,
    /// piecewise-constant sections: (z_start, section) sorted by z_start; the first starts at 0
    pub sections: Vec<(f64, Section)>,
    /// Winkler foundation pieces (z0, z1, modulus [N/m²])
    pub foundation: Vec<(f64, f64, f64)>,
    pub timoshenko: bool,
    /// rigid masses; those at a required node are exact, others are distributed by the shape functions
    pub masses: Vec<RigidMass>,
    /// rotational springs to ground (z [m], k [N·m/rad]) — z must be a required node
    pub rot_springs: Vec<(f64, f64)>,
    pub housing: Option<Housing>,
    /// positions that must be nodes (sensor, hammer, mouth, property changes)
    pub nodes: Vec<f64>,
    /// if set, the mesh is designed for this foundation modulus [N/m²] instead of the actual one (a mesh that
    /// does not change with k)
    pub k_mesh: Option<f64>,
}

/// Mesh density: maximum element length inside the bushing and outside it [m].
#[derive(Clone, Copy, Debug)]
pub struct MeshSpec {
    pub h_clamp: f64,
    pub h_free: f64,
    /// element length × β limit inside the bushing
    pub beta_h: f64,
}

/// Fine mesh used for the truth models (verified against the exact two-span frequencies to < 2e-5).
pub const FINE: MeshSpec = MeshSpec { h_clamp: 3.0e-3, h_free: 3.0e-3, beta_h: 0.25 };
/// Coarser mesh used only for the detectability screening (same mesh for the clean and the effect model).
pub const COARSE: MeshSpec = MeshSpec { h_clamp: 5.0e-3, h_free: 6.0e-3, beta_h: 0.4 };

/// Assembled matrices with the node coordinates.
pub struct Assembled {
    pub z: Vec<f64>,
    pub k: DMatrix<f64>,
    pub m: DMatrix<f64>,
    /// index of the first housing DOF (== 2·nodes when there is a housing)
    pub n_bar_dofs: usize,
}

/// Eigen-solution: ω² ascending, mass-normalised shapes as columns (φᵀ M φ = 1).
pub struct Modes {
    pub z: Vec<f64>,
    pub lambda: Vec<f64>,
    pub shapes: DMatrix<f64>,
    pub n_bar_dofs: usize,
    pub m: DMatrix<f64>,
}

impl BarModel {
    fn section_at(&self, z: f64) -> Section {
        let mut s = self.sections[0].1;
        for (z0, sec) in &self.sections {
            if z >= *z0 {
                s = *sec;
            }
        }
        s
    }

    fn foundation_at(&self, z: f64) -> f64 {
        self.foundation.iter().filter(|(a, b, _)| z > *a && z < *b).map(|(_, _, k)| *k).sum()
    }

    /// Node coordinates: all break points, each interval split evenly to the mesh density.
    fn mesh(&self, spec: MeshSpec, l2: f64) -> Vec<f64> {
        let mut bp = vec![0.0, self.length, l2];
        bp.extend(self.nodes.iter().copied());
        bp.extend(self.sections.iter().map(|s| s.0));
        for (a, b, _) in &self.foundation {
            bp.push(*a);
            bp.push(*b);
        }
        bp.retain(|z| *z >= 0.0 && *z <= self.length);
        bp.sort_by(f64::total_cmp);
        bp.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        let mut z = vec![bp[0]];
        for w in bp.windows(2) {
            // inside the bushing also resolve the foundation's decay length 1/β, β = (k/(4EI))^¼ [1/m]
            let zm = 0.5 * (w[0] + w[1]);
            let kf = self.k_mesh.unwrap_or_else(|| self.foundation_at(zm));
            let beta = (kf / (4.0 * self.section_at(zm).ei)).sqrt().sqrt();
            let h = if w[1] <= l2 + 1e-12 { spec.h_clamp.min(spec.beta_h / beta.max(1e-9)) } else { spec.h_free };
            let n = ((w[1] - w[0]) / h).ceil().max(1.0) as usize;
            for i in 1..=n {
                z.push(w[0] + (w[1] - w[0]) * i as f64 / n as f64);
            }
        }
        z
    }

    /// Assemble K and M on the given mesh density. `l2` [m] is the clamped length (mesh density switch).
    pub fn assemble(&self, spec: MeshSpec, l2: f64) -> Assembled {
        let z = self.mesh(spec, l2);
        let nn = z.len();
        let nb = 2 * nn;
        let nh = match self.housing {
            None => 0,
            Some(h) => 1 + usize::from(h.rocking.is_some()),
        };
        let n = nb + nh;
        let mut k = DMatrix::<f64>::zeros(n, n);
        let mut m = DMatrix::<f64>::zeros(n, n);
        for e in 0..nn - 1 {
            let h = z[e + 1] - z[e];
            let zm = 0.5 * (z[e] + z[e + 1]);
            let sec = self.section_at(zm);
            let kw = self.foundation_at(zm);
            let (ke, me, fe) = if self.timoshenko { timoshenko_element(sec, kw, h) } else { eb_element(sec, kw, h) };
            for a in 0..4 {
                for b in 0..4 {
                    k[(2 * e + a, 2 * e + b)] += ke[a][b] + fe[a][b];
                    m[(2 * e + a, 2 * e + b)] += me[a][b];
                }
            }
            if let (Some(hs), true) = (self.housing, kw > 0.0) {
                // foundation energy ½∫k (v − y − α(z − z_p))² dz: couple bar DOFs with the housing DOFs
                let gl = gauss_legendre(4);
                let mut c = [[0.0; 4]; 2]; // ∫ k N_a · g_j, g = [1, (z − z_p)]
                let mut hh = [[0.0; 2]; 2];
                for (x, w) in &gl {
                    let xi = 0.5 * (x + 1.0);
                    let zz = z[e] + xi * h;
                    let nv = hermite(xi, h);
                    let g = [1.0, zz - hs.z_pivot];
                    let wt = w * 0.5 * h * kw;
                    for a in 0..4 {
                        for j in 0..2 {
                            c[j][a] += wt * nv[a] * g[j];
                        }
                    }
                    for i in 0..2 {
                        for j in 0..2 {
                            hh[i][j] += wt * g[i] * g[j];
                        }
                    }
                }
                for j in 0..nh {
                    for a in 0..4 {
                        k[(2 * e + a, nb + j)] -= c[j][a];
                        k[(nb + j, 2 * e + a)] -= c[j][a];
                    }
                    for i in 0..nh {
                        k[(nb + i, nb + j)] += hh[i][j];
                    }
                }
            }
        }
        for rm in &self.masses {
            // position inside an element: consistent distribution N(ξ)ᵀ [m, me; me, j] N(ξ)
            let e = (0..nn - 1).find(|&e| rm.z <= z[e + 1] + 1e-12).unwrap_or(nn - 2);
            let h = z[e + 1] - z[e];
            let xi = ((rm.z - z[e]) / h).clamp(0.0, 1.0);
            let nv = hermite(xi, h);
            let nt = hermite_slope(xi, h);
            for a in 0..4 {
                for b in 0..4 {
                    m[(2 * e + a, 2 * e + b)] +=
                        rm.m * nv[a] * nv[b] + rm.m * rm.e * (nv[a] * nt[b] + nt[a] * nv[b]) + rm.j * nt[a] * nt[b];
                }
            }
        }
        for (zs, ks) in &self.rot_springs {
            let i = nearest(&z, *zs);
            k[(2 * i + 1, 2 * i + 1)] += ks;
        }
        if let Some(hs) = self.housing {
            m[(nb, nb)] += hs.mass;
            k[(nb, nb)] += hs.k_t;
            if let Some((j, kr)) = hs.rocking {
                m[(nb + 1, nb + 1)] += j;
                k[(nb + 1, nb + 1)] += kr;
            }
        }
        Assembled { z, k, m, n_bar_dofs: nb }
    }
}

/// Index of the node nearest to z.
pub fn nearest(z: &[f64], x: f64) -> usize {
    let mut best = 0;
    for (i, zi) in z.iter().enumerate() {
        if (zi - x).abs() < (z[best] - x).abs() {
            best = i;
        }
    }
    best
}

/// Hermite cubic shape functions for v at ξ ∈ [0, 1] of an element of length h (DOFs v1, θ1, v2, θ2).
pub fn hermite(xi: f64, h: f64) -> [f64; 4] {
    let x2 = xi * xi;
    let x3 = x2 * xi;
    [1.0 - 3.0 * x2 + 2.0 * x3, h * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, h * (x3 - x2)]
}

/// dN/dz of the Hermite functions [1/m].
pub fn hermite_slope(xi: f64, h: f64) -> [f64; 4] {
    let x2 = xi * xi;
    [(-6.0 * xi + 6.0 * x2) / h, 1.0 - 4.0 * xi + 3.0 * x2, (6.0 * xi - 6.0 * x2) / h, 3.0 * x2 - 2.0 * xi]
}

type M4 = [[f64; 4]; 4];

/// Euler–Bernoulli element: stiffness, consistent mass, consistent foundation (modulus kw [N/m²]).
fn eb_element(s: Section, kw: f64, h: f64) -> (M4, M4, M4) {
    let c = s.ei / (h * h * h);
    let h2 = h * h;
    let ke = [
        [12.0 * c, 6.0 * h * c, -12.0 * c, 6.0 * h * c],
        [6.0 * h * c, 4.0 * h2 * c, -6.0 * h * c, 2.0 * h2 * c],
        [-12.0 * c, -6.0 * h * c, 12.0 * c, -6.0 * h * c],
        [6.0 * h * c, 2.0 * h2 * c, -6.0 * h * c, 4.0 * h2 * c],
    ];
    let base = [
        [156.0, 22.0 * h, 54.0, -13.0 * h],
        [22.0 * h, 4.0 * h2, 13.0 * h, -3.0 * h2],
        [54.0, 13.0 * h, 156.0, -22.0 * h],
        [-13.0 * h, -3.0 * h2, -22.0 * h, 4.0 * h2],
    ];
    let scale = |f: f64| base.map(|r| r.map(|v| v * f * h / 420.0));
    (ke, scale(s.rho_a), scale(kw))
}

/// Timoshenko element (Friedman & Kosmatka 1993): stiffness, consistent translational + rotary mass,
/// consistent foundation (the translational mass pattern with ρA → kw).
fn timoshenko_element(s: Section, kw: f64, h: f64) -> (M4, M4, M4) {
    let p = 12.0 * s.ei / (s.kga * h * h);
    let h2 = h * h;
    let c = s.ei / (h * h * h * (1.0 + p));
    let ke = [
        [12.0 * c, 6.0 * h * c, -12.0 * c, 6.0 * h * c],
        [6.0 * h * c, (4.0 + p) * h2 * c, -6.0 * h * c, (2.0 - p) * h2 * c],
        [-12.0 * c, -6.0 * h * c, 12.0 * c, -6.0 * h * c],
        [6.0 * h * c, (2.0 - p) * h2 * c, -6.0 * h * c, (4.0 + p) * h2 * c],
    ];
    let p2 = p * p;
    let m1 = 70.0 * p2 + 147.0 * p + 78.0;
    let m2 = (35.0 * p2 + 77.0 * p + 44.0) * h / 4.0;
    let m3 = 35.0 * p2 + 63.0 * p + 27.0;
    let m4 = -(35.0 * p2 + 63.0 * p + 26.0) * h / 4.0;
    let m5 = (7.0 * p2 + 14.0 * p + 8.0) * h2 / 4.0;
    let m6 = -(7.0 * p2 + 14.0 * p + 6.0) * h2 / 4.0;
    let tr = [[m1, m2, m3, m4], [m2, m5, -m4, m6], [m3, -m4, m1, -m2], [m4, m6, -m2, m5]];
    let m7 = 36.0;
    let m8 = (3.0 - 15.0 * p) * h;
    let m9 = (10.0 * p2 + 5.0 * p + 4.0) * h2;
    let m10 = (5.0 * p2 - 5.0 * p - 1.0) * h2;
    let rot = [[m7, m8, -m7, m8], [m8, m9, -m8, m10], [-m7, -m8, m7, -m8], [m8, m10, -m8, m9]];
    let ft = h / (210.0 * (1.0 + p) * (1.0 + p));
    let fr = 1.0 / (30.0 * (1.0 + p) * (1.0 + p) * h);
    let mut me = [[0.0; 4]; 4];
    let mut fe = [[0.0; 4]; 4];
    for a in 0..4 {
        for b in 0..4 {
            me[a][b] = s.rho_a * ft * tr[a][b] + s.rho_i * fr * rot[a][b];
            fe[a][b] = kw * ft * tr[a][b];
        }
    }
    (ke, me, fe)
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton iteration on the Legendre polynomial).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = dm::cos(std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5));
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

/// Solve K φ = ω² M φ: Cholesky M = L Lᵀ (nalgebra), symmetric eigen-decomposition (nalgebra) of
/// L⁻¹ K L⁻ᵀ, φ = L⁻ᵀ y (mass-normalised). M is banded, so is L: the triangular solves run over L's profile.
pub fn solve(a: Assembled, with_vectors: bool) -> Result<Modes, String> {
    let n = a.m.nrows();
    let chol = nalgebra::Cholesky::new(a.m.clone()).ok_or("mass matrix not positive definite")?;
    let l = chol.l();
    // profile of L: first non-zero column of every row, last non-zero row of every column
    let first: Vec<usize> = (0..n).map(|i| (0..=i).find(|&j| l[(i, j)] != 0.0).unwrap_or(i)).collect();
    let mut last: Vec<usize> = (0..n).collect();
    for (i, f) in first.iter().enumerate() {
        for lj in last.iter_mut().take(i).skip(*f) {
            *lj = (*lj).max(i);
        }
    }
    let ls = l.as_slice(); // column-major: (i, j) at j·n + i
    let lower = |b: &mut DMatrix<f64>| {
        for x in b.as_mut_slice().chunks_mut(n) {
            for i in 0..n {
                let mut acc = x[i];
                for j in first[i]..i {
                    acc -= ls[j * n + i] * x[j];
                }
                x[i] = acc / ls[i * n + i];
            }
        }
    };
    let mut x = a.k.clone();
    lower(&mut x); // L⁻¹ K
    let mut s = x.transpose();
    lower(&mut s); // L⁻¹ K L⁻ᵀ
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (s[(i, j)] + s[(j, i)]);
            s[(i, j)] = v;
            s[(j, i)] = v;
        }
    }
    let (lambda, shapes) = if with_vectors {
        let eig = SymmetricEigen::new(s);
        let mut phi = eig.eigenvectors;
        for y in phi.as_mut_slice().chunks_mut(n) {
            for i in (0..n).rev() {
                let mut acc = y[i];
                for j in i + 1..=last[i] {
                    acc -= ls[i * n + j] * y[j];
                }
                y[i] = acc / ls[i * n + i];
            }
        }
        (eig.eigenvalues, phi)
    } else {
        (s.symmetric_eigenvalues(), DMatrix::zeros(0, 0))
    };
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&i, &j| lambda[i].total_cmp(&lambda[j]));
    let lam: Vec<f64> = idx.iter().map(|&i| lambda[i]).collect();
    let shapes = if with_vectors { shapes.select_columns(idx.iter()) } else { shapes };
    Ok(Modes { z: a.z, lambda: lam, shapes, n_bar_dofs: a.n_bar_dofs, m: a.m })
}

impl Modes {
    /// Natural frequencies [Hz].
    pub fn freqs(&self) -> Vec<f64> {
        self.lambda.iter().map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect()
    }

    /// Mass-normalised transverse displacement of mode `k` at the node nearest z [1/√kg].
    pub fn v_at(&self, k: usize, z: f64) -> f64 {
        self.shapes[(2 * nearest(&self.z, z), k)]
    }

    /// Share of mode k's kinetic energy carried by the housing DOFs (0 without a housing).
    pub fn housing_share(&self, k: usize) -> f64 {
        let n = self.shapes.nrows();
        if self.n_bar_dofs == n {
            return 0.0;
        }
        let phi: DVector<f64> = self.shapes.column(k).into_owned();
        let mut h = DVector::zeros(n);
        for i in self.n_bar_dofs..n {
            h[i] = phi[i];
        }
        (h.transpose() * &self.m * &phi)[(0, 0)].clamp(0.0, 1.0)
    }
}
