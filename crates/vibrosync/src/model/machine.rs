//! The machine: the rigid body on its supports, the rotors, the motors and the named body
//! points. Validated once ([`crate::Spec::validate`]) and immutable afterwards: its fields are
//! private and read through accessors; a changed machine is a new one
//! ([`crate::model::Model::variant`]).

use crate::motor::nameplate::{NameplateReport, Rating};
use crate::motor::supply::Supply;
use crate::motor::{MotorModel, MotorParams};
use serde::Serialize;

/// A body degree of freedom: the six small rigid-body motions about the reference point G.
/// The paper uses x, y, psi and theta.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Dof {
    /// Translation along the body x axis, m.
    X,
    /// Translation along the body y axis (vertical when gravity is on), m.
    Y,
    /// Translation along the body z axis (the direction of the rotor shafts), m.
    Z,
    /// psi: rotation about the x axis, rad.
    Psi,
    /// theta: rotation about the y axis, rad.
    Theta,
    /// rz: rotation about the z axis (the shaft direction), rad. (phi is the rotors' angle.)
    Rz,
}

/// Number of body coordinates (x, y, z, psi, theta, rz).
pub const NDOF: usize = 6;

impl Dof {
    /// All degrees of freedom, in state order.
    pub const ALL: [Dof; NDOF] = [Dof::X, Dof::Y, Dof::Z, Dof::Psi, Dof::Theta, Dof::Rz];

    /// Index in the full (x, y, z, psi, theta, rz) vector.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Name as written in scenarios.
    pub fn name(self) -> &'static str {
        ["x", "y", "z", "psi", "theta", "rz"][self as usize]
    }

    /// Whether the coordinate is a rotation.
    pub fn is_rotation(self) -> bool {
        self.index() >= 3
    }

    /// Unit of the coordinate.
    pub fn unit(self) -> &'static str {
        if self.is_rotation() {
            "rad"
        } else {
            "m"
        }
    }

    /// Unit of a stiffness along or about the coordinate.
    pub fn stiffness_unit(self) -> &'static str {
        if self.is_rotation() {
            "N m/rad"
        } else {
            "N/m"
        }
    }

    /// Unit of a damping coefficient along or about the coordinate.
    pub fn damping_unit(self) -> &'static str {
        if self.is_rotation() {
            "N m s/rad"
        } else {
            "N s/m"
        }
    }
}

/// A support element: spring and damper between a body point and the ground.
#[derive(Debug, Clone, Serialize)]
pub struct Support {
    /// Name (from the scenario, or `support[k]`).
    pub name: String,
    /// Attachment point in the body frame, m.
    pub position: [f64; 3],
    /// Stiffness along x, y, z, N/m.
    pub stiffness: [f64; 3],
    /// Damping along x, y, z, N s/m.
    pub damping: [f64; 3],
    /// Rotational stiffness about x, y, z, N m/rad.
    pub rotational_stiffness: [f64; 3],
    /// Rotational damping about x, y, z, N m s/rad.
    pub rotational_damping: [f64; 3],
}

/// A 6 x 6 matrix over the full body coordinates (x, y, z, psi, theta, rz).
pub type Mat6 = [[f64; NDOF]; NDOF];

/// The map from the body coordinates to the displacement of a body point p (small rotations,
/// rotation matrix (A.2) linearized): u = (x, y, z) + (psi, theta, rz) x p, as rows of a 3 x 6
/// matrix. Its transpose maps a force at p to the generalized forces.
pub fn point_map(p: &[f64; 3]) -> [[f64; NDOF]; 3] {
    let [a, b, c] = *p;
    [
        [1.0, 0.0, 0.0, 0.0, c, -b],
        [0.0, 1.0, 0.0, -c, 0.0, a],
        [0.0, 0.0, 1.0, b, -a, 0.0],
    ]
}

/// The rigid body on its springs.
#[derive(Debug, Clone, Serialize)]
pub struct Body {
    /// Active degrees of freedom, in state order.
    pub dofs: Vec<Dof>,
    /// M: total mass including the eccentric masses, kg.
    pub mass: f64,
    /// J_psi, J_theta, J_rz: moments of inertia about G's x, y, z axes (eccentric masses at
    /// their centres included; J_rz also the rotors' J_0), kg m^2; 0 where not given.
    pub inertia: [f64; 3],
    /// The tensor's off-diagonal entries J_xy, J_xz, J_yz (given, or the eccentric masses'
    /// share by default), kg m^2.
    pub products: [f64; 3],
    /// Per-DOF support stiffness k_x, k_y, k_z, k_psi, k_theta, k_rz.
    pub stiffness: [f64; NDOF],
    /// Per-DOF damping coefficients f_x, ..., f_rz.
    pub damping: [f64; NDOF],
    /// Support elements at body points.
    pub supports: Vec<Support>,
}

impl Body {
    /// Diagonal inertia of a degree of freedom: M for the translations, J for the rotations.
    pub fn diagonal_inertia(&self, d: Dof) -> f64 {
        match d {
            Dof::X | Dof::Y | Dof::Z => self.mass,
            Dof::Psi => self.inertia[0],
            Dof::Theta => self.inertia[1],
            Dof::Rz => self.inertia[2],
        }
    }

    /// The diagonal of the coupled stiffness matrix for a DOF (per-DOF spring plus supports).
    pub fn diagonal_stiffness(&self, d: Dof) -> f64 {
        self.stiffness_matrix()[d.index()][d.index()]
    }

    /// The diagonal of the coupled damping matrix for a DOF.
    pub fn diagonal_damping(&self, d: Dof) -> f64 {
        self.damping_matrix()[d.index()][d.index()]
    }

    /// Undamped natural frequency omega_i = sqrt(k_ii / inertia_i) of the DOF alone (eq. 14),
    /// rad/s (the coupled modes: [`Machine::modes`]).
    pub fn natural_frequency(&self, d: Dof) -> f64 {
        (self.diagonal_stiffness(d) / self.diagonal_inertia(d)).sqrt()
    }

    /// Damping ratio xi_i = f_ii / (2 sqrt(inertia_i k_ii)) of the DOF alone (eq. 14).
    pub fn damping_ratio(&self, d: Dof) -> f64 {
        let k = self.diagonal_stiffness(d);
        if k > 0.0 {
            self.diagonal_damping(d) / (2.0 * (self.diagonal_inertia(d) * k).sqrt())
        } else {
            f64::INFINITY
        }
    }

    /// A 6 x 6 matrix restricted to the active DOFs, row-major n_b x n_b.
    pub fn active(&self, m: &Mat6) -> Vec<f64> {
        let nb = self.dofs.len();
        let mut a = vec![0.0; nb * nb];
        for (r, dr) in self.dofs.iter().enumerate() {
            for (c, dc) in self.dofs.iter().enumerate() {
                a[r * nb + c] = m[dr.index()][dc.index()];
            }
        }
        a
    }

    /// Whether a degree of freedom is active.
    pub fn has(&self, d: Dof) -> bool {
        self.dofs.contains(&d)
    }

    /// Whether the supports couple the coordinates (any support element, or nothing but the
    /// per-DOF values).
    pub fn has_supports(&self) -> bool {
        !self.supports.is_empty()
    }

    /// The 6 x 6 stiffness matrix: per-DOF values on the diagonal plus, for each support,
    /// T_p^T diag(k) T_p ([`point_map`]) and its rotational stiffness.
    pub fn stiffness_matrix(&self) -> Mat6 {
        self.assemble(&self.stiffness, |s| (s.stiffness, s.rotational_stiffness))
    }

    /// The 6 x 6 damping matrix, assembled like [`Body::stiffness_matrix`].
    pub fn damping_matrix(&self) -> Mat6 {
        self.assemble(&self.damping, |s| (s.damping, s.rotational_damping))
    }

    fn assemble(&self, diag: &[f64; NDOF], of: impl Fn(&Support) -> ([f64; 3], [f64; 3])) -> Mat6 {
        let mut m = [[0.0; NDOF]; NDOF];
        for (j, v) in diag.iter().enumerate() {
            m[j][j] = *v;
        }
        for s in &self.supports {
            let (lin, rot) = of(s);
            let t = point_map(&s.position);
            for (a, ka) in lin.iter().enumerate() {
                for r in 0..NDOF {
                    for c in 0..NDOF {
                        m[r][c] += t[a][r] * ka * t[a][c];
                    }
                }
            }
            for (a, ka) in rot.iter().enumerate() {
                m[3 + a][3 + a] += ka;
            }
        }
        m
    }
}

/// One eccentric rotor.
#[derive(Debug, Clone, Serialize)]
pub struct Rotor {
    /// m_i, kg.
    pub mass: f64,
    /// r, m.
    pub radius: f64,
    /// Centre in the body frame, m.
    pub position: [f64; 3],
    /// +1 or -1: the geometric angle of the mass is `direction * phi`.
    pub direction: f64,
    /// j_0i, kg m^2 (without the eccentric mass).
    pub inertia: f64,
    /// f_i, N m s/rad.
    pub shaft_damping: f64,
    /// Coulomb friction torque T_f, N m (applied as T_f tanh(omega / FRICTION_SPEED)).
    pub friction_torque: f64,
    /// Index of the driving motor.
    pub motor: usize,
    /// phi_i(0), rad.
    pub initial_angle: f64,
    /// dphi_i/dt(0), rad/s.
    pub initial_speed: f64,
}

/// Speed scale of the friction smoothing T_f tanh(omega / FRICTION_SPEED), rad/s: at the
/// operating speed (~94 rad/s for the paper's rig) tanh = 1 to 1e-80, at rest the torque vanishes
/// (no stick-slip discontinuity for the integrator).
pub const FRICTION_SPEED: f64 = 0.5;

impl Rotor {
    /// Friction torque opposing the rotation at speed `omega`, N m.
    pub fn friction(&self, omega: f64) -> f64 {
        self.friction_torque * (omega / FRICTION_SPEED).tanh()
    }

    /// J_0i = j_0i + m_i r^2 (eq. 9).
    pub fn total_inertia(&self) -> f64 {
        self.inertia + self.mass * self.radius * self.radius
    }
}

/// One motor, of any kind ([`crate::motor`]).
#[derive(Debug, Clone, Serialize)]
pub struct Motor {
    /// Name from the scenario.
    pub name: String,
    /// Time-domain model.
    pub model: MotorModel,
    /// Kind and electrical parameters.
    pub params: MotorParams,
    /// The `[motor.nameplate]`: the rating, whether the circuit was fitted to it, and every
    /// figure against the model (docs/motors.md). `None` without a nameplate.
    pub nameplate: Option<NameplateReport>,
    /// The supply's start ramp and reversal (docs/motors.md §4).
    pub supply: Supply,
}

impl Motor {
    /// The motor's rating (rated output, torque, current, speed), for checks of overload
    /// against it; `None` when the scenario gives no `[motor.nameplate]`. The current is RMS
    /// per phase of the equivalent star (the line current), the quantity the simulation
    /// reports as `current_<motor>_a`.
    pub fn rating(&self) -> Option<&Rating> {
        self.nameplate.as_ref().map(|n| &n.rating)
    }
}

/// A named body point.
#[derive(Debug, Clone, Serialize)]
pub struct BodyPoint {
    /// Name.
    pub name: String,
    /// Position in the body frame, m.
    pub position: [f64; 3],
}

/// The validated machine: body, rotors, motors and named points.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub(super) name: String,
    pub(super) description: String,
    pub(super) gravity: f64,
    pub(super) body: Body,
    pub(super) rotors: Vec<Rotor>,
    pub(super) motors: Vec<Motor>,
    pub(super) points: Vec<BodyPoint>,
}

impl Machine {
    /// Scenario name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Scenario description.
    pub fn description(&self) -> &str {
        &self.description
    }
    /// Gravity along -y, m/s^2 (0 = off).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }
    /// The body on its supports.
    pub fn body(&self) -> &Body {
        &self.body
    }
    /// The rotors, in scenario order.
    pub fn rotors(&self) -> &[Rotor] {
        &self.rotors
    }
    /// The motors, in scenario order.
    pub fn motors(&self) -> &[Motor] {
        &self.motors
    }
    /// The named body points.
    pub fn points(&self) -> &[BodyPoint] {
        &self.points
    }
    /// l_psi = sqrt(J_psi / M) (eq. 14), m.
    pub fn l_psi(&self) -> f64 {
        (self.body.inertia[0] / self.body.mass).sqrt()
    }

    /// The constant 6 x 6 body mass matrix M_b over (x, y, z, psi, theta, rz) (docs/model.md
    /// §1): M on the translations, the inertia tensor (moments and off-diagonal entries) on the
    /// rotations, and the first moment S = sum m_i p_i of the eccentric masses at their centres
    /// coupling them, -[S x] (x-theta: sum m_i z_i; y-psi: -sum m_i z_i; the (m1 - m2) l0 terms
    /// of the paper's machine). G is the centre of mass of the body without the eccentric
    /// masses, so nothing else has a first moment.
    pub fn body_mass_matrix(&self) -> Mat6 {
        Machine::mass_matrix_of(&self.body, &self.rotors)
    }

    /// [`Machine::body_mass_matrix`] of a body and its rotors.
    pub fn mass_matrix_of(b: &Body, rotors: &[Rotor]) -> Mat6 {
        let mut m = [[0.0; NDOF]; NDOF];
        for (j, row) in m.iter_mut().enumerate().take(3) {
            row[j] = b.mass;
        }
        for k in 0..3 {
            m[3 + k][3 + k] = b.inertia[k];
        }
        let pairs = [(3, 4), (3, 5), (4, 5)];
        for (&(r, c), &v) in pairs.iter().zip(&b.products) {
            m[r][c] = v;
            m[c][r] = v;
        }
        let mut s = [0.0; 3];
        for r in rotors {
            for (sk, pk) in s.iter_mut().zip(r.position) {
                *sk += r.mass * pk;
            }
        }
        // -[S x] in rows (x, y, z), columns (psi, theta, rz).
        let block = [[0.0, s[2], -s[1]], [-s[2], 0.0, s[0]], [s[1], -s[0], 0.0]];
        for (r, row) in block.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                m[r][3 + c] += v;
                m[3 + c][r] += v;
            }
        }
        m
    }

    /// A 6 x 6 matrix restricted to the active DOFs, row-major n_b x n_b.
    pub fn active(&self, m: &Mat6) -> Vec<f64> {
        self.body.active(m)
    }

    /// The named time scales of the model (the candidates for its fastest eigenvalue), fastest
    /// first: body modes sqrt(k / m) and damping rates f / m per DOF, the rotors' shaft damping
    /// f_i / J_0i, friction slope T_fi / (0.5 rad/s J_0i) and gravity sqrt(m_i g r_i / J_0i), and the
    /// motors' electrical rates: R_s / (sigma L_s), R_r / (sigma L_r) and omega_s of an induction
    /// motor (sigma = 1 - L_m^2 / (L_s L_r)), R / L of a DC motor.
    pub fn time_scales(&self) -> Vec<TimeScale> {
        let mut out = Vec::new();
        let m = self;
        let b = m.body();
        for &d in &b.dofs {
            let (mass, k, c) = (
                b.diagonal_inertia(d),
                b.diagonal_stiffness(d),
                b.diagonal_damping(d),
            );
            let n = d.name();
            out.push(TimeScale {
                rate: (k / mass).sqrt(),
                what: format!("body.stiffness.{n} / inertia ({k:e} / {mass:e})"),
                electrical: false,
            });
            out.push(TimeScale {
                rate: c / mass,
                what: format!("body.damping.{n} / inertia ({c:e} / {mass:e})"),
                electrical: false,
            });
        }
        for (i, r) in m.rotors().iter().enumerate() {
            let j0 = r.total_inertia();
            out.push(TimeScale {
                rate: r.shaft_damping / j0,
                what: format!(
                    "rotor[{i}].shaft_damping / J_0 ({:e} / {j0:e})",
                    r.shaft_damping
                ),
                electrical: false,
            });
            out.push(TimeScale {
                rate: r.friction_torque / (FRICTION_SPEED * j0),
                what: format!(
                    "rotor[{i}].friction_torque / (0.5 rad/s J_0) ({:e} / {:e})",
                    r.friction_torque,
                    FRICTION_SPEED * j0
                ),
                electrical: false,
            });
            let g = m.gravity();
            out.push(TimeScale {
                rate: (r.mass * g * r.radius / j0).sqrt(),
                what: format!(
                    "gravity x rotor[{i}] m r / J_0 ({g:e} x {:e} x {:e} / {j0:e})",
                    r.mass, r.radius
                ),
                electrical: false,
            });
        }
        for (k, mo) in m.motors().iter().enumerate() {
            if mo.model == MotorModel::QuasiStatic {
                continue;
            }
            match &mo.params {
                MotorParams::Induction(p) => {
                    let sigma = 1.0 - p.lm * p.lm / (p.ls * p.lr);
                    out.push(TimeScale {
                        rate: p.rs / (sigma * p.ls),
                        what: format!(
                            "motor[{k}].rs / (sigma ls) ({:e} / ({sigma:.3e} x {:e}))",
                            p.rs, p.ls
                        ),
                        electrical: true,
                    });
                    out.push(TimeScale {
                        rate: p.rr / (sigma * p.lr),
                        what: format!(
                            "motor[{k}].rr / (sigma lr) ({:e} / ({sigma:.3e} x {:e}))",
                            p.rr, p.lr
                        ),
                        electrical: true,
                    });
                    out.push(TimeScale {
                        rate: p.omega_s,
                        what: format!("motor[{k}].frequency (omega_s = {:.4e} rad/s)", p.omega_s),
                        electrical: true,
                    });
                }
                MotorParams::Dc(p) => out.push(TimeScale {
                    rate: p.armature_resistance / p.armature_inductance,
                    what: format!(
                        "motor[{k}].armature_resistance / armature_inductance ({:e} / {:e})",
                        p.armature_resistance, p.armature_inductance
                    ),
                    electrical: true,
                }),
            }
        }
        out.retain(|s| s.rate > 0.0 && !s.rate.is_nan());
        out.sort_by(|a, b| b.rate.total_cmp(&a.rate));
        out
    }

    /// The undamped natural modes of the supported body on its active DOFs (K v = omega^2 M_b v,
    /// the rotors' masses at their centres included), by increasing frequency. A free
    /// direction (zero stiffness) is a mode at 0 Hz.
    pub fn modes(&self) -> Vec<Mode> {
        let nb = self.body.dofs.len();
        let k = self.active(&self.body.stiffness_matrix());
        let m = self.active(&self.body_mass_matrix());
        let damp = self.active(&self.body.damping_matrix());
        let Some((values, vectors)) = crate::linalg::generalized_eigen(&k, &m, nb) else {
            return vec![];
        };
        (0..nb)
            .map(|c| {
                let mut shape: Vec<f64> = (0..nb).map(|r| vectors[r * nb + c]).collect();
                // The vectors are M-orthonormal: the modal damping is v^T C v = 2 xi omega.
                let vcv: f64 = (0..nb)
                    .map(|r| {
                        (0..nb)
                            .map(|q| shape[r] * damp[r * nb + q] * shape[q])
                            .sum::<f64>()
                    })
                    .sum();
                let big = shape
                    .iter()
                    .fold(0.0f64, |a, v| if v.abs() > a.abs() { *v } else { a });
                if big != 0.0 {
                    shape.iter_mut().for_each(|v| *v /= big);
                }
                let w = values[c].max(0.0).sqrt();
                Mode {
                    frequency_hz: w / (2.0 * std::f64::consts::PI),
                    damping_ratio: if w > 0.0 {
                        vcv / (2.0 * w)
                    } else {
                        f64::INFINITY
                    },
                    shape: self
                        .body
                        .dofs
                        .iter()
                        .zip(shape)
                        .map(|(d, v)| (d.name().to_string(), v))
                        .collect(),
                }
            })
            .collect()
    }
}

/// A natural mode of the supported body.
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Modal damping ratio v^T C v / (2 omega v^T M v) (exact when C is proportional to M and
    /// K; the modes' coupling through C is left out), infinite for a free mode.
    #[serde(serialize_with = "crate::units::serialize_extended")]
    pub damping_ratio: f64,
    /// Shape over the active DOFs (m and rad), scaled so that the largest entry is 1.
    pub shape: Vec<(String, f64)>,
}

impl Mode {
    /// The shape as text: the entries above 1 % of the largest, e.g. `x 1, theta -0.42`.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = self
            .shape
            .iter()
            .filter(|(_, v)| v.abs() >= 0.01)
            .map(|(n, v)| format!("{n} {v:.3}"))
            .collect();
        parts.join(", ")
    }
}

/// One time scale of the model: a rate and the inputs that set it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TimeScale {
    /// Rate, 1/s (a natural angular frequency or an inverse time constant).
    pub rate: f64,
    /// The inputs, in words (`rotor[0].shaft_damping / J_0 (1e6 / 0.0184)`).
    pub what: String,
    /// Whether an implicit method (ark436) treats it implicitly (the motors' electrical states).
    pub electrical: bool,
}
