//! Vibration as it is measured, per steady window: at the body's G and every named point the
//! displacement, velocity and acceleration amplitudes (also in g), the stroke, the direction of
//! vibration and the motion type; the force into every support element (static and dynamic)
//! and their total; per motor the mean electrical input, mechanical output, losses,
//! efficiency, power factor, RMS current and torque. Definitions, units and formulas:
//! docs/measured.md (equation numbers M1–M12 there).
//!
//! All functions are pure functions of the model and the sampled trajectory; they need the
//! velocities, accelerations and powers of the samples ([`Trajectory::has_rates`]).

use crate::dynamics::point_displacement;
use crate::model::{point_map, Dof, Model, NDOF};
use crate::motion::{self, MotionClass};
use crate::motor::MotorParams;
use crate::simulate::Trajectory;
use crate::units::rpm;
use serde::Serialize;

/// Standard gravity g_n, m/s^2: the unit of `acceleration_g` and the weight behind the static
/// support loads (whatever the scenario's `gravity` switch, which only adds the gravity torque
/// on the eccentric masses).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The measured vibration of one steady window.
#[derive(Debug, Clone, Serialize)]
pub struct Measured {
    /// The body's G first (name `G`), then every named point in the scenario's order.
    pub points: Vec<PointVibration>,
    /// The force into each support: every `[[support]]` element, then every per-DOF spring
    /// and damper (`body.stiffness`, `body.damping`) with a nonzero coefficient.
    pub supports: Vec<SupportLoad>,
    /// The sum of all supports' forces on the body, reduced to G.
    pub support_total: SupportTotal,
    /// One entry per motor, in the scenario's order.
    pub motors: Vec<MotorPower>,
}

/// The vibration of one body point over a window (eqs. M1–M5).
#[derive(Debug, Clone, Serialize)]
pub struct PointVibration {
    /// `G` or the point's name.
    pub name: String,
    /// Position in the body frame, m.
    #[serde(rename = "position_m")]
    pub position: [f64; 3],
    /// Displacement amplitude: the semi-major axis of the path (eq. M1), m.
    pub displacement_m: f64,
    /// Velocity amplitude: the semi-major axis of the velocity's path (eq. M2), m/s.
    pub velocity_m_s: f64,
    /// RMS of the velocity's magnitude about its mean (eq. M3; the measure of ISO 10816 /
    /// ISO 20816), m/s.
    pub velocity_rms_m_s: f64,
    /// Acceleration amplitude: the semi-major axis of the acceleration's path (eq. M2), m/s^2.
    pub acceleration_m_s2: f64,
    /// The acceleration amplitude in units of [`STANDARD_GRAVITY`] (eq. M4).
    pub acceleration_g: f64,
    /// Stroke: peak-to-peak displacement along the main axis, twice `displacement_m` (eq. M5), m.
    pub stroke_m: f64,
    /// Main axis of the motion ellipse (unit vector in the body frame; [`motion::PointMotion`]).
    pub main_axis: [f64; 3],
    /// Angle of the main axis in the x-y plane from x towards y, in (-90, 90], deg.
    pub direction_deg: f64,
    /// Angle between the path and the x-y plane, deg.
    pub tilt_deg: f64,
    /// The motion type of the path.
    pub motion: MotionClass,
}

/// The load on one support over a window (eqs. M6–M8). Forces are those the body exerts on
/// the support (minus the support's force on the body), in the body axes.
#[derive(Debug, Clone, Serialize)]
pub struct SupportLoad {
    /// The element's name, or `dof <name>` for a per-DOF spring and damper.
    pub name: String,
    /// `element` or `dof`.
    pub kind: &'static str,
    /// Unit of the force values: `N`, or `N m` for a per-DOF spring on a rotation.
    pub unit: &'static str,
    /// The static load: the element's share of the machine's weight (eq. M7), `null` where the
    /// weight cannot be placed (no active, restrained y DOF).
    pub static_force: Option<[f64; 3]>,
    /// Dynamic amplitude: the semi-major axis of the path of the fluctuating force k u + c u'
    /// (eq. M6).
    pub dynamic_amplitude: f64,
    /// Mean of the fluctuating force over the window (0 in a steady harmonic window).
    pub dynamic_mean: [f64; 3],
    /// Largest magnitude of static plus fluctuating force over the window (the static part
    /// taken as 0 where unknown).
    pub peak: f64,
    /// Dynamic amplitude of the element's moment from its rotational stiffness and damping,
    /// N m (0 without them, and for per-DOF entries).
    pub dynamic_moment_nm: f64,
}

/// The sum of all support forces on the body, reduced to G (eq. M8).
#[derive(Debug, Clone, Serialize)]
pub struct SupportTotal {
    /// Semi-major axis of the path of the total support force on the body, N.
    pub force_amplitude_n: f64,
    /// Semi-major axis of the path of the total support moment about G, N m.
    pub moment_amplitude_nm: f64,
    /// The static total carried by the supports: the weight M g_n along -y (force the body
    /// exerts on them), `null` where the static loads are not known.
    pub static_force_n: Option<[f64; 3]>,
}

/// The share of a motor's rating it uses, from its nameplate (docs/motors.md); `null` for a
/// motor without one.
#[derive(Debug, Clone, Serialize)]
pub struct AgainstRating {
    /// Mean mechanical output over rated output.
    pub power_share: f64,
    /// RMS current over rated current.
    pub current_share: f64,
    /// Mean torque over rated torque.
    pub torque_share: f64,
}

/// Power and current of one motor over a window (eqs. M9–M12).
#[derive(Debug, Clone, Serialize)]
pub struct MotorPower {
    /// The motor's name.
    pub name: String,
    /// Whether its supply is on during the window.
    pub on: bool,
    /// Mean electrical input power (eq. M9), W.
    pub input_w: f64,
    /// Mean mechanical output T_e omega at the shaft (eq. M9), W.
    pub output_w: f64,
    /// Mean copper losses (stator and rotor windings, or armature), W.
    pub copper_loss_w: f64,
    /// input - output - copper losses: the mean rate of change of the motor's magnetic energy
    /// (0 in a steady window up to the sampling; eq. M10), W.
    pub magnetic_rate_w: f64,
    /// output / input (eq. M11); `null` when the input is not positive.
    pub efficiency: Option<f64>,
    /// Power factor P / (3 U I_rms) of an induction motor (eq. M12); `null` for a DC motor or
    /// without current.
    pub power_factor: Option<f64>,
    /// RMS current over the window: sqrt of the mean of the squared instantaneous RMS current
    /// (stator phase current of an induction motor, armature current of a DC motor), A.
    pub current_rms_a: f64,
    /// Mean electromagnetic torque, N m.
    pub torque_mean_nm: f64,
    /// RMS electromagnetic torque, N m.
    pub torque_rms_nm: f64,
    /// Mean speed of the motor's rotor, r/min.
    pub speed_rpm: f64,
    /// The motor's load against its rating (nameplate): `null` for a motor without one.
    pub against_rating: Option<AgainstRating>,
}

/// The fluctuating support forces at one instant (eqs. M6, M8): what the body exerts on its
/// supports through their springs and dampers, k u + c u', at the body coordinates `q` and
/// rates `qd` (measured from the static equilibrium: the static share of eq. M7 is not
/// included).
#[derive(Debug, Clone, PartialEq)]
pub struct SupportForces {
    /// Per `[[support]]` element, in the model's order: its force along x, y, z, N.
    pub elements: Vec<[f64; 3]>,
    /// Per active body DOF with a per-DOF spring or damper: k q_j + c q_j', N (translation) or
    /// N m (rotation).
    pub dof_springs: Vec<(Dof, f64)>,
    /// The sum over all supports, reduced to G: (K q + C q') of the translations, N.
    pub total_force: [f64; 3],
    /// Its moment about G: (K q + C q') of the rotations psi, theta, rz, N m.
    pub total_moment: [f64; 3],
}

/// [`SupportForces`] at one sample.
pub fn support_forces(model: &Model, q: &[f64; NDOF], qd: &[f64; NDOF]) -> SupportForces {
    let body = model.machine().body();
    let elements = body
        .supports
        .iter()
        .map(|e| {
            let t = point_map(&e.position);
            let at = |q: &[f64; NDOF]| -> [f64; 3] {
                [0, 1, 2].map(|r| (0..NDOF).map(|c| t[r][c] * q[c]).sum())
            };
            let (u, ud) = (at(q), at(qd));
            [0, 1, 2].map(|c| e.stiffness[c] * u[c] + e.damping[c] * ud[c])
        })
        .collect();
    let dof_springs = body
        .dofs
        .iter()
        .filter(|d| body.stiffness[d.index()] != 0.0 || body.damping[d.index()] != 0.0)
        .map(|d| {
            let j = d.index();
            (*d, body.stiffness[j] * q[j] + body.damping[j] * qd[j])
        })
        .collect();
    let (kk, cc) = (body.stiffness_matrix(), body.damping_matrix());
    let mut g = [0.0; NDOF];
    for (r, gr) in g.iter_mut().enumerate() {
        *gr = (0..NDOF).map(|c| kk[r][c] * q[c] + cc[r][c] * qd[c]).sum();
    }
    SupportForces {
        elements,
        dof_springs,
        total_force: [g[0], g[1], g[2]],
        total_moment: [g[3], g[4], g[5]],
    }
}

/// Semi-major axis of the path of a vector signal (sqrt(2 lambda_max) of its covariance).
fn semi_major(v: &[[f64; 3]]) -> f64 {
    motion::from_samples(v).semi_axes_m[0]
}

/// Mean of a vector signal.
fn mean3(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    let mut m = [0.0; 3];
    for x in v {
        for c in 0..3 {
            m[c] += x[c] / n;
        }
    }
    m
}

/// The static displacement of the body under its weight M g_n along -y applied at the
/// machine's centre of mass (the eccentric masses at their rotor centres): K q_s = T_c^T
/// (0, -M g_n, 0) on the active DOFs (eq. M7). `None` without an active y DOF or when K is
/// singular on the active DOFs.
pub fn static_deflection(model: &Model) -> Option<[f64; NDOF]> {
    let m = model.machine();
    let body = m.body();
    if !body.has(Dof::Y) {
        return None;
    }
    let mut c = [0.0; 3];
    for r in m.rotors() {
        for (k, ck) in c.iter_mut().enumerate() {
            *ck += r.mass * r.position[k] / body.mass;
        }
    }
    let t = point_map(&c);
    let w = -body.mass * STANDARD_GRAVITY;
    let k = body.active(&body.stiffness_matrix());
    let n = body.dofs.len();
    let mut f: Vec<f64> = body.dofs.iter().map(|d| t[1][d.index()] * w).collect();
    let l = crate::linalg::cholesky(&k, n, 1e-12)?;
    // Forward and back substitution with the lower factor L (row-major), K = L L^T.
    for i in 0..n {
        for j in 0..i {
            f[i] -= l[i * n + j] * f[j];
        }
        f[i] /= l[i * n + i];
    }
    for i in (0..n).rev() {
        for j in i + 1..n {
            f[i] -= l[j * n + i] * f[j];
        }
        f[i] /= l[i * n + i];
    }
    let mut q = [0.0; NDOF];
    for (d, v) in body.dofs.iter().zip(f) {
        q[d.index()] = v;
    }
    Some(q)
}

/// The samples of `idx` that span a whole number of revolutions of the fastest rotor, counted
/// back from the last one (all of them when that rotor turns less than once): amplitudes from
/// a covariance are exact for a harmonic motion only over whole periods (over 59.8 periods the
/// rest would bias them by up to 1/(4 omega T), 7e-4).
fn whole_revolutions<'a>(traj: &Trajectory, idx: &'a [usize]) -> std::borrow::Cow<'a, [usize]> {
    let (first, last) = (idx[0], idx[idx.len() - 1]);
    let Some(fast) = (0..traj.nr).max_by(|&a, &b| {
        let turn = |i: usize| (traj.phi(last, i) - traj.phi(first, i)).abs();
        turn(a).total_cmp(&turn(b))
    }) else {
        return idx.into();
    };
    let turn = |s: usize| (traj.phi(last, fast) - traj.phi(s, fast)).abs();
    let full = (turn(first) / std::f64::consts::TAU).floor() * std::f64::consts::TAU;
    if full <= 0.0 {
        return idx.into();
    }
    // The last sample from which the rotor turns at least `full` to the end, or the one after
    // it if that is nearer to `full`.
    let k = idx.iter().rposition(|&s| turn(s) >= full).unwrap_or(0);
    let k = if k + 1 < idx.len() && (turn(idx[k + 1]) - full).abs() < (turn(idx[k]) - full).abs() {
        k + 1
    } else {
        k
    };
    // The end sample and the start sample are the same phase: keep one of them.
    idx[k + 1..].to_vec().into()
}

/// The measured vibration over the samples `idx` of `traj` (one steady window); `None` when the
/// trajectory lacks the velocities, accelerations or powers, or with fewer than two samples.
pub fn measure_window(
    model: &Model,
    traj: &Trajectory,
    idx: &[usize],
    on: &[bool],
) -> Option<Measured> {
    if !traj.has_rates() || idx.len() < 2 {
        return None;
    }
    let idx = whole_revolutions(traj, idx);
    let idx: &[usize] = &idx;
    let machine = model.machine();
    let mut named: Vec<(String, [f64; 3])> = vec![("G".into(), [0.0; 3])];
    named.extend(
        machine
            .points()
            .iter()
            .map(|p| (p.name.clone(), p.position)),
    );
    let points = named
        .into_iter()
        .map(|(name, p)| {
            let u: Vec<[f64; 3]> = idx
                .iter()
                .map(|&s| point_displacement(&traj.q[s], &p))
                .collect();
            let v: Vec<[f64; 3]> = idx
                .iter()
                .map(|&s| point_displacement(&traj.qd[s], &p))
                .collect();
            let a: Vec<[f64; 3]> = idx
                .iter()
                .map(|&s| point_displacement(&traj.qdd[s], &p))
                .collect();
            let path = motion::from_samples(&u);
            let vm = mean3(&v);
            let vrms = (v
                .iter()
                .map(|x| (0..3).map(|c| (x[c] - vm[c]).powi(2)).sum::<f64>())
                .sum::<f64>()
                / v.len() as f64)
                .sqrt();
            let acc = semi_major(&a);
            PointVibration {
                name,
                position: p,
                displacement_m: path.semi_axes_m[0],
                velocity_m_s: semi_major(&v),
                velocity_rms_m_s: vrms,
                acceleration_m_s2: acc,
                acceleration_g: acc / STANDARD_GRAVITY,
                stroke_m: 2.0 * path.semi_axes_m[0],
                main_axis: path.major_axis,
                direction_deg: path.direction_deg,
                tilt_deg: path.tilt_deg,
                motion: path.class,
            }
        })
        .collect();

    let body = machine.body();
    let qs = static_deflection(model);
    let mut supports = Vec::new();
    for e in &body.supports {
        let t = point_map(&e.position);
        let at = |q: &[f64; NDOF]| -> [f64; 3] {
            let mut u = [0.0; 3];
            for (r, ur) in u.iter_mut().enumerate() {
                *ur = (0..NDOF).map(|c| t[r][c] * q[c]).sum();
            }
            u
        };
        // Rotations (psi, theta, rz) of the body: the element's rotational spring sees them.
        let rot = |q: &[f64; NDOF]| [q[3], q[4], q[5]];
        let force: Vec<[f64; 3]> = idx
            .iter()
            .map(|&s| {
                let (u, ud) = (at(&traj.q[s]), at(&traj.qd[s]));
                [0, 1, 2].map(|c| e.stiffness[c] * u[c] + e.damping[c] * ud[c])
            })
            .collect();
        let moment: Vec<[f64; 3]> = idx
            .iter()
            .map(|&s| {
                let (r, rd) = (rot(&traj.q[s]), rot(&traj.qd[s]));
                [0, 1, 2]
                    .map(|c| e.rotational_stiffness[c] * r[c] + e.rotational_damping[c] * rd[c])
            })
            .collect();
        let static_force = qs.map(|q| {
            let u = at(&q);
            [0, 1, 2].map(|c| e.stiffness[c] * u[c])
        });
        supports.push(load(
            e.name.clone(),
            "element",
            "N",
            static_force,
            &force,
            semi_major(&moment),
        ));
    }
    for d in &body.dofs {
        let (k, c) = (body.stiffness[d.index()], body.damping[d.index()]);
        if k == 0.0 && c == 0.0 {
            continue;
        }
        let axis = d.index() % 3;
        let along = |v: f64| {
            let mut f = [0.0; 3];
            f[axis] = v;
            f
        };
        let force: Vec<[f64; 3]> = idx
            .iter()
            .map(|&s| along(k * traj.q[s][d.index()] + c * traj.qd[s][d.index()]))
            .collect();
        let static_force = qs.map(|q| along(k * q[d.index()]));
        supports.push(load(
            format!("dof {}", d.name()),
            "dof",
            if d.is_rotation() { "N m" } else { "N" },
            static_force,
            &force,
            0.0,
        ));
    }

    // The total generalized support force on the body, -(K q + C q'), reduced to G.
    let (kk, cc) = (body.stiffness_matrix(), body.damping_matrix());
    let gen: Vec<[f64; NDOF]> = idx
        .iter()
        .map(|&s| {
            let mut f = [0.0; NDOF];
            for (r, fr) in f.iter_mut().enumerate() {
                *fr = -(0..NDOF)
                    .map(|c| kk[r][c] * traj.q[s][c] + cc[r][c] * traj.qd[s][c])
                    .sum::<f64>();
            }
            f
        })
        .collect();
    let fsum: Vec<[f64; 3]> = gen.iter().map(|f| [f[0], f[1], f[2]]).collect();
    let msum: Vec<[f64; 3]> = gen.iter().map(|f| [f[3], f[4], f[5]]).collect();
    let support_total = SupportTotal {
        force_amplitude_n: semi_major(&fsum),
        moment_amplitude_nm: semi_major(&msum),
        static_force_n: qs.map(|_| [0.0, -body.mass * STANDARD_GRAVITY, 0.0]),
    };

    let n = idx.len() as f64;
    let motors = machine
        .motors()
        .iter()
        .enumerate()
        .map(|(k, mo)| {
            let rotor = machine
                .rotors()
                .iter()
                .position(|r| r.motor == k)
                .unwrap_or(0);
            let nm = traj.nm;
            let mean = |f: &dyn Fn(usize) -> f64| idx.iter().map(|&s| f(s)).sum::<f64>() / n;
            let input = mean(&|s| traj.power_in[s * nm + k]);
            let output = mean(&|s| traj.torque(s, k) * traj.omega(s, rotor));
            let copper = mean(&|s| traj.copper_loss[s * nm + k]);
            let current = mean(&|s| traj.current(s, k).powi(2)).sqrt();
            let power_factor = match mo.params {
                MotorParams::Induction(p) if current > 0.0 && on[k] => {
                    Some(input / (3.0 * p.voltage_rms * current))
                }
                _ => None,
            };
            MotorPower {
                name: mo.name.clone(),
                on: on[k],
                input_w: input,
                output_w: output,
                copper_loss_w: copper,
                magnetic_rate_w: input - output - copper,
                efficiency: (input > 0.0).then(|| output / input),
                power_factor,
                current_rms_a: current,
                torque_mean_nm: mean(&|s| traj.torque(s, k)),
                torque_rms_nm: mean(&|s| traj.torque(s, k).powi(2)).sqrt(),
                speed_rpm: rpm(mean(&|s| traj.omega(s, rotor))),
                against_rating: mo.rating().map(|r| AgainstRating {
                    power_share: output / r.power,
                    current_share: current / r.current,
                    torque_share: mean(&|s| traj.torque(s, k)).abs() / r.torque,
                }),
            }
        })
        .collect();
    Some(Measured {
        points,
        supports,
        support_total,
        motors,
    })
}

/// A support's load from its fluctuating force samples and static share.
fn load(
    name: String,
    kind: &'static str,
    unit: &'static str,
    static_force: Option<[f64; 3]>,
    force: &[[f64; 3]],
    dynamic_moment_nm: f64,
) -> SupportLoad {
    let st = static_force.unwrap_or([0.0; 3]);
    let peak = force
        .iter()
        .map(|f| ((f[0] + st[0]).powi(2) + (f[1] + st[1]).powi(2) + (f[2] + st[2]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    SupportLoad {
        name,
        kind,
        unit,
        static_force,
        dynamic_amplitude: semi_major(force),
        dynamic_mean: mean3(force),
        peak,
        dynamic_moment_nm,
    }
}

impl Measured {
    /// The points in words: `G 1.406 mm, 0.132 m/s, 1.27 g, stroke 2.81 mm at 90.0 deg`, one
    /// entry per point joined by `; `.
    pub fn describe_points(&self) -> String {
        self.points
            .iter()
            .map(|p| {
                if p.motion == MotionClass::Still {
                    return format!("{} still", p.name);
                }
                format!(
                    "{} {:.3} mm, {:.4} m/s, {:.3} g, stroke {:.3} mm at {:.1} deg",
                    p.name,
                    p.displacement_m * 1e3,
                    p.velocity_m_s,
                    p.acceleration_g,
                    p.stroke_m * 1e3,
                    p.direction_deg
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// The supports in words: the total dynamic force and moment, and the most loaded support.
    pub fn describe_supports(&self) -> String {
        let most = self
            .supports
            .iter()
            .max_by(|a, b| a.peak.total_cmp(&b.peak))
            .map(|s| {
                format!(
                    ", most loaded {} (dynamic {:.1} {u}, peak {:.1} {u})",
                    s.name,
                    s.dynamic_amplitude,
                    s.peak,
                    u = s.unit
                )
            })
            .unwrap_or_default();
        format!(
            "supports: dynamic total {:.1} N and {:.1} N m at G{most}",
            self.support_total.force_amplitude_n, self.support_total.moment_amplitude_nm
        )
    }

    /// The motors in words: `motor1 512.3 W in, 389.0 W out, efficiency 0.759, power factor
    /// 0.412, 1.51 A RMS, 4.15 N m` for each motor that is on.
    pub fn describe_motors(&self) -> String {
        let on: Vec<String> = self
            .motors
            .iter()
            .filter(|m| m.on)
            .map(|m| {
                let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
                format!(
                    "{} {:.1} W in, {:.1} W out, efficiency {}, power factor {}, {:.3} A RMS, {:.3} N m",
                    m.name,
                    m.input_w,
                    m.output_w,
                    opt(m.efficiency),
                    opt(m.power_factor),
                    m.current_rms_a,
                    m.torque_mean_nm
                )
            })
            .collect();
        if on.is_empty() {
            "motors: all off".into()
        } else {
            format!("motors: {}", on.join("; "))
        }
    }
}

/// The measured vibration as one sentence for a report, starting with a space (empty without
/// a measurement): ` Measured: G ...; supports: ...; motors: ...`.
pub fn describe(m: Option<&Measured>) -> String {
    match m {
        Some(m) => format!(
            " Measured: {}; {}; {}.",
            m.describe_points(),
            m.describe_supports(),
            m.describe_motors()
        ),
        None => String::new(),
    }
}
