//! Dormand–Prince 8(5,3) with step control and Hairer's 7th-order dense output.
//!
//! The method of `dop853` (E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential
//! Equations I*, 2nd ed., Springer 1993, Section II.10; Hairer's Fortran code `dop853.f` of
//! 1993/2004): 12 stages for the 8th-order solution, the combined 5th- and 3rd-order error
//! estimate, the FSAL evaluation f(t + h, y_new) and three more stages for the dense output
//! `contd8`. The coefficients below are the published ones of `dop853.f` (also given, with the
//! same digits, in the `ode_solvers` crate's `butcher_tableau.rs` and in SciPy's
//! `dop853_coefficients.py`), written as (stage, coefficient) lists of their nonzero entries.
//!
//! No stiffness detection: the problem is not stiff (electrical poles near -270 1/s against
//! steps of milliseconds, docs/model.md §3), so the test of `dop853.f` is left out. The step
//! loop is the [`super::driver`]'s, with `dop853.f`'s step-size controller.

use super::control::{self, Weights};
use super::driver::{AdaptiveMethod, Driver, Limits};
use super::{DenseStep, Integrator, OdeSystem, Stats};
use crate::error::Result;

/// Nonzero coefficients of one row: (stage index from 0, coefficient).
type Row = &'static [(usize, f64)];

// The coefficients keep the published digits so that they can be checked against the source.
#[allow(clippy::excessive_precision)]
mod tableau {
    use super::Row;

    /// Nodes c_1..c_16 (`dop853.f`: c_12 = c_13 = 1, the stages at t + h).
    pub const C: [f64; 16] = [
        0.0,
        0.526001519587677318785587544488e-1,
        0.789002279381515978178381316732e-1,
        0.118350341907227396726757197510,
        0.281649658092772603273242802490,
        0.333333333333333333333333333333,
        0.25,
        0.307692307692307692307692307692,
        0.651282051282051282051282051282,
        0.6,
        0.857142857142857142857142857142,
        1.0,
        1.0,
        0.1,
        0.2,
        0.777777777777777777777777777778,
    ];

    /// Rows a_2.. a_12 of the 12 stages of the step (`dop853.f` a21..a1211).
    pub const A: [Row; 11] = [
        &[(0, 5.26001519587677318785587544488e-2)],
        &[
            (0, 1.97250569845378994544595329183e-2),
            (1, 5.91751709536136983633785987549e-2),
        ],
        &[
            (0, 2.95875854768068491816892993775e-2),
            (2, 8.87627564304205475450678981324e-2),
        ],
        &[
            (0, 2.41365134159266685502369798665e-1),
            (2, -8.84549479328286085344864962717e-1),
            (3, 9.24834003261792003115737966543e-1),
        ],
        &[
            (0, 3.7037037037037037037037037037e-2),
            (3, 1.70828608729473871279604482173e-1),
            (4, 1.25467687566822425016691814123e-1),
        ],
        &[
            (0, 3.7109375e-2),
            (3, 1.70252211019544039314978060272e-1),
            (4, 6.02165389804559606850219397283e-2),
            (5, -1.7578125e-2),
        ],
        &[
            (0, 3.70920001185047927108779319836e-2),
            (3, 1.70383925712239993810214054705e-1),
            (4, 1.07262030446373284651809199168e-1),
            (5, -1.53194377486244017527936158236e-2),
            (6, 8.27378916381402288758473766002e-3),
        ],
        &[
            (0, 6.24110958716075717114429577812e-1),
            (3, -3.36089262944694129406857109825e0),
            (4, -8.68219346841726006818189891453e-1),
            (5, 2.75920996994467083049415600797e1),
            (6, 2.01540675504778934086186788979e1),
            (7, -4.34898841810699588477366255144e1),
        ],
        &[
            (0, 4.77662536438264365890433908527e-1),
            (3, -2.48811461997166764192642586468e0),
            (4, -5.90290826836842996371446475743e-1),
            (5, 2.12300514481811942347288949897e1),
            (6, 1.52792336328824235832596922938e1),
            (7, -3.32882109689848629194453265587e1),
            (8, -2.03312017085086261358222928593e-2),
        ],
        &[
            (0, -9.3714243008598732571704021658e-1),
            (3, 5.18637242884406370830023853209e0),
            (4, 1.09143734899672957818500254654e0),
            (5, -8.14978701074692612513997267357e0),
            (6, -1.85200656599969598641566180701e1),
            (7, 2.27394870993505042818970056734e1),
            (8, 2.49360555267965238987089396762e0),
            (9, -3.0467644718982195003823669022e0),
        ],
        &[
            (0, 2.27331014751653820792359768449e0),
            (3, -1.05344954667372501984066689879e1),
            (4, -2.00087205822486249909675718444e0),
            (5, -1.79589318631187989172765950534e1),
            (6, 2.79488845294199600508499808837e1),
            (7, -2.85899827713502369474065508674e0),
            (8, -8.87285693353062954433549289258e0),
            (9, 1.23605671757943030647266201528e1),
            (10, 6.43392746015763530355970484046e-1),
        ],
    ];

    /// Weights b_1..b_12 of the 8th-order solution (`dop853.f` b1..b12).
    pub const B: Row = &[
        (0, 5.42937341165687622380535766363e-2),
        (5, 4.45031289275240888144113950566e0),
        (6, 1.89151789931450038304281599044e0),
        (7, -5.8012039600105847814672114227e0),
        (8, 3.1116436695781989440891606237e-1),
        (9, -1.52160949662516078556178806805e-1),
        (10, 2.01365400804030348374776537501e-1),
        (11, 4.47106157277725905176885569043e-2),
    ];

    /// Weights of the 3rd-order estimate (`dop853.f` bhh1..bhh3).
    pub const BHH: Row = &[
        (0, 0.244094488188976377952755905512),
        (8, 0.733846688281611857341361741547),
        (11, 0.220588235294117647058823529412e-1),
    ];

    /// Weights of the 5th-order error estimate (`dop853.f` er1..er12).
    pub const ER: Row = &[
        (0, 0.1312004499419488073250102996e-1),
        (5, -0.1225156446376204440720569753e1),
        (6, -0.4957589496572501915214079952),
        (7, 0.1664377182454986536961530415e1),
        (8, -0.3503288487499736816886487290),
        (9, 0.3341791187130174790297318841),
        (10, 0.8192320648511571246570742613e-1),
        (11, -0.2235530786388629525884427845e-1),
    ];

    /// Rows a_14, a_15, a_16 of the dense-output stages (`dop853.f` a141..a1615); stage 13 is
    /// f(t + h, y_new).
    pub const A_DENSE: [Row; 3] = [
        &[
            (0, 5.61675022830479523392909219681e-2),
            (6, 2.53500210216624811088794765333e-1),
            (7, -2.46239037470802489917441475441e-1),
            (8, -1.24191423263816360469010140626e-1),
            (9, 1.5329179827876569731206322685e-1),
            (10, 8.20105229563468988491666602057e-3),
            (11, 7.56789766054569976138603589584e-3),
            (12, -8.298e-3),
        ],
        &[
            (0, 3.18346481635021405060768473261e-2),
            (5, 2.83009096723667755288322961402e-2),
            (6, 5.35419883074385676223797384372e-2),
            (7, -5.49237485713909884646569340306e-2),
            (10, -1.08347328697249322858509316994e-4),
            (11, 3.82571090835658412954920192323e-4),
            (12, -3.40465008687404560802977114492e-4),
            (13, 1.41312443674632500278074618366e-1),
        ],
        &[
            (0, -4.28896301583791923408573538692e-1),
            (5, -4.69762141536116384314449447206e0),
            (6, 7.68342119606259904184240953878e0),
            (7, 4.06898981839711007970213554331e0),
            (8, 3.56727187455281109270669543021e-1),
            (12, -1.39902416515901462129418009734e-3),
            (13, 2.9475147891527723389556272149e0),
            (14, -9.15095847217987001081870187138e0),
        ],
    ];

    /// Dense-output weights d_4j..d_7j over the 16 stages (`dop853.f` d41..d716).
    pub const D: [Row; 4] = [
        &[
            (0, -0.84289382761090128651353491142e1),
            (5, 0.56671495351937776962531783590),
            (6, -0.30689499459498916912797304727e1),
            (7, 0.23846676565120698287728149680e1),
            (8, 0.21170345824450282767155149946e1),
            (9, -0.87139158377797299206789907490),
            (10, 0.22404374302607882758541771650e1),
            (11, 0.63157877876946881815570249290),
            (12, -0.88990336451333310820698117400e-1),
            (13, 0.18148505520854727256656404962e2),
            (14, -0.91946323924783554000451984436e1),
            (15, -0.44360363875948939664310572000e1),
        ],
        &[
            (0, 0.10427508642579134603413151009e2),
            (5, 0.24228349177525818288430175319e3),
            (6, 0.16520045171727028198505394887e3),
            (7, -0.37454675472269020279518312152e3),
            (8, -0.22113666853125306036270938578e2),
            (9, 0.77334326684722638389603898808e1),
            (10, -0.30674084731089398182061213626e2),
            (11, -0.93321305264302278729567221706e1),
            (12, 0.15697238121770843886131091075e2),
            (13, -0.31139403219565177677282850411e2),
            (14, -0.93529243588444783865713862664e1),
            (15, 0.35816841486394083752465898540e2),
        ],
        &[
            (0, 0.19985053242002433820987653617e2),
            (5, -0.38703730874935176555105901742e3),
            (6, -0.18917813819516756882830838328e3),
            (7, 0.52780815920542364900561016686e3),
            (8, -0.11573902539959630126141871134e2),
            (9, 0.68812326946963000169666922661e1),
            (10, -0.10006050966910838403183860980e1),
            (11, 0.77771377980534432092869265740),
            (12, -0.27782057523535084065932004339e1),
            (13, -0.60196695231264120758267380846e2),
            (14, 0.84320405506677161018159903784e2),
            (15, 0.11992291136182789328035130030e2),
        ],
        &[
            (0, -0.25693933462703749003312586129e2),
            (5, -0.15418974869023643374053993627e3),
            (6, -0.23152937917604549567536039109e3),
            (7, 0.35763911791061412378285349910e3),
            (8, 0.93405324183624310003907691704e2),
            (9, -0.37458323136451633156875139351e2),
            (10, 0.10409964950896230045147246184e3),
            (11, 0.29840293426660503123344363579e2),
            (12, -0.43533456590011143754432175058e2),
            (13, 0.96324553959188282948394950600e2),
            (14, -0.39177261675615439165231486172e2),
            (15, -0.14972683625798562581422125276e3),
        ],
    ];
}

use tableau::{A, A_DENSE, B, BHH, C, D, ER};

/// out_i = sum_j a_j k_j,i over the nonzero entries of `row` (inlined into each caller, where
/// `row` is a constant).
#[inline(always)]
fn combine(out: &mut [f64], k: &[Vec<f64>], row: Row) {
    let (j0, a0) = row[0];
    for (o, kj) in out.iter_mut().zip(&k[j0]) {
        *o = a0 * kj;
    }
    for &(j, a) in &row[1..] {
        for (o, kj) in out.iter_mut().zip(&k[j]) {
            *o += a * kj;
        }
    }
}

/// out_i = y_i + h sum_j a_j k_j,i (a stage argument).
#[inline(always)]
fn stage_argument(out: &mut [f64], y: &[f64], h: f64, k: &[Vec<f64>], row: Row) {
    combine(out, k, row);
    for (o, yi) in out.iter_mut().zip(y) {
        *o = yi + h * *o;
    }
}

/// sum_j a_j k_j[i] over the nonzero entries of `row`, in the order of [`combine`].
#[inline(always)]
fn weighted(row: Row, k: &[&[f64]; 16], i: usize) -> f64 {
    let (j0, a0) = row[0];
    let mut s = a0 * k[j0][i];
    for &(j, a) in &row[1..] {
        s += a * k[j][i];
    }
    s
}

/// The dense-output coefficients rcont5..rcont8 of `dop853.f`, c_m = h sum_j d_mj k_j over the
/// four rows of D, state by state (the operations and their order of [`combine`]). A function
/// of its own that is not inlined: its outputs are distinct arguments, which the compiler
/// knows not to overlap the stages, so the loop over the states does all four rows at once.
/// Returns whether they are finite (they are not when a dense-output stage is not).
#[inline(never)]
fn dense_weights(
    c4: &mut [f64],
    c5: &mut [f64],
    c6: &mut [f64],
    c7: &mut [f64],
    k: &[Vec<f64>; 16],
    h: f64,
) -> bool {
    let n = c4.len();
    let k: [&[f64]; 16] = std::array::from_fn(|j| &k[j][..n]);
    let (c5, c6, c7) = (&mut c5[..n], &mut c6[..n], &mut c7[..n]);
    let mut finite = true;
    for i in 0..n {
        c4[i] = weighted(D[0], &k, i) * h;
        c5[i] = weighted(D[1], &k, i) * h;
        c6[i] = weighted(D[2], &k, i) * h;
        c7[i] = weighted(D[3], &k, i) * h;
        // Row 4 weighs all three dense-output stages (nonzero d_4,14..d_4,16): it is not
        // finite where one of them is not.
        finite &= c4[i].is_finite();
    }
    finite
}

/// Dormand–Prince 8(5,3) with step-size control and 7th-order dense output.
///
/// Step control is that of `dop853.f` with its defaults: safety 0.9, step ratio within
/// [1/3, 6], exponent 1/8, no step increase right after a rejection (beta = 0, no PI part).
#[derive(Debug, Clone)]
pub struct Dop853 {
    /// Relative tolerance.
    pub rtol: f64,
    /// Largest step, s.
    pub max_step: f64,
    /// Step budget over all calls.
    pub max_steps: u64,
    /// The step loop with `dop853.f`'s controller.
    driver: Driver<Stages, control::Dop853Control>,
}

/// The stage storage of [`Dop853`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Stages {
    /// Stages k_1..k_16 (k_13 = f(t + h, y_new), the next step's k_1).
    k: [Vec<f64>; 16],
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    /// sum_j b_j k_j.
    kb: Vec<f64>,
    cont: [Vec<f64>; 8],
}

impl Dop853 {
    /// A new integrator with the given relative tolerance, largest step and step budget.
    pub fn new(rtol: f64, max_step: f64, max_steps: u64) -> Self {
        Dop853 {
            rtol,
            max_step,
            max_steps,
            driver: Driver::new(Stages::default(), control::Dop853Control),
        }
    }
}

/// The interpolant of one dop853 step (`contd8`).
pub(crate) struct Dop853Dense<'a> {
    t0: f64,
    t1: f64,
    h: f64,
    cont: &'a [Vec<f64>; 8],
}

impl DenseStep for Dop853Dense<'_> {
    fn t_start(&self) -> f64 {
        self.t0
    }
    fn t_end(&self) -> f64 {
        self.t1
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        // `contd8` of dop853.f.
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let [c0, c1, c2, c3, c4, c5, c6, c7] = self.cont;
        for i in 0..out.len() {
            let conpar = c4[i] + s * (c5[i] + s1 * (c6[i] + s * c7[i]));
            out[i] = c0[i] + s * (c1[i] + s1 * (c2[i] + s * (c3[i] + s1 * conpar)));
        }
    }
}

impl AdaptiveMethod for Stages {
    type System<'s> = dyn OdeSystem + 's;
    type Dense<'a> = Dop853Dense<'a>;
    const FSAL: bool = true;

    fn resize(&mut self, n: usize) {
        if self.ytmp.len() != n {
            for v in self.k.iter_mut().chain(self.cont.iter_mut()) {
                *v = vec![0.0; n];
            }
            self.ytmp = vec![0.0; n];
            self.ynew = vec![0.0; n];
            self.kb = vec![0.0; n];
        }
    }

    #[inline]
    fn first_stage(&mut self, sys: &mut (dyn OdeSystem + '_), t: f64, y: &[f64], evals: &mut u64) {
        sys.rhs(t, y, &mut self.k[0]);
        *evals += 1;
    }

    #[inline(never)]
    fn try_step(
        &mut self,
        sys: &mut (dyn OdeSystem + '_),
        weights: &Weights,
        t: f64,
        h: f64,
        y: &[f64],
        evals: &mut u64,
    ) -> f64 {
        let n = y.len();
        // Stages 2..12.
        for (s, row) in A.iter().enumerate() {
            let s = s + 1;
            let (done, rest) = self.k.split_at_mut(s);
            stage_argument(&mut self.ytmp, y, h, done, row);
            sys.rhs(t + C[s] * h, &self.ytmp, &mut rest[0]);
        }
        *evals += 11;
        combine(&mut self.kb, &self.k, B);
        for ((yn, yi), kb) in self.ynew.iter_mut().zip(y.iter()).zip(&self.kb) {
            *yn = yi + h * kb;
        }
        // Error estimate of dop853.f: the 5th-order estimate, corrected by the 3rd-order one.
        let (mut err5, mut err3) = (0.0, 0.0);
        combine(&mut self.ytmp, &self.k, ER);
        for (i, yi) in y.iter().enumerate() {
            let sk = weights.scale(i, *yi, self.ynew[i]);
            let e3 = self.kb[i] - BHH.iter().map(|&(j, b)| b * self.k[j][i]).sum::<f64>();
            err5 += (self.ytmp[i] / sk) * (self.ytmp[i] / sk);
            err3 += (e3 / sk) * (e3 / sk);
        }
        let mut deno = err5 + 0.01 * err3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * err5 * (1.0 / (n as f64 * deno)).sqrt()
    }

    #[inline(never)]
    fn accept(
        &mut self,
        sys: &mut (dyn OdeSystem + '_),
        t: f64,
        t_new: f64,
        h: f64,
        y: &mut [f64],
        evals: &mut u64,
    ) -> Result<()> {
        let n = y.len();
        // Stage 13: f(t + h, y_new), the next step's first stage.
        sys.rhs(t_new, &self.ynew, &mut self.k[12]);
        *evals += 1;
        if self.k[12].iter().any(|v| !v.is_finite()) {
            return Err(control::non_finite_error(t_new));
        }
        // Stages 14..16 of the dense output.
        for (s, row) in A_DENSE.iter().enumerate() {
            let s = s + 13;
            let (done, rest) = self.k.split_at_mut(s);
            stage_argument(&mut self.ytmp, y, h, done, row);
            sys.rhs(t + C[s] * h, &self.ytmp, &mut rest[0]);
        }
        *evals += 3;
        // Dense output coefficients (dop853.f, rcont1..rcont8).
        {
            let [c0, c1, c2, c3, rest @ ..] = &mut self.cont;
            let (k1, k13) = (&self.k[0], &self.k[12]);
            for i in 0..n {
                let ydiff = self.ynew[i] - y[i];
                let bspl = h * k1[i] - ydiff;
                c0[i] = y[i];
                c1[i] = ydiff;
                c2[i] = bspl;
                c3[i] = ydiff - h * k13[i] - bspl;
            }
            let [c4, c5, c6, c7] = rest;
            if !dense_weights(c4, c5, c6, c7, &self.k, h) {
                return Err(control::non_finite_error(t_new));
            }
        }
        y.copy_from_slice(&self.ynew);
        self.k.swap(0, 12);
        Ok(())
    }

    fn dense(&mut self, t: f64, t_new: f64, h: f64) -> Dop853Dense<'_> {
        Dop853Dense {
            t0: t,
            t1: t_new,
            h,
            cont: &self.cont,
        }
    }
}

impl Integrator for Dop853 {
    fn name(&self) -> &'static str {
        "dop853 (Dormand-Prince 8(5,3), dense output)"
    }

    fn stats(&self) -> Stats {
        self.driver.stats
    }

    fn integrate(
        &mut self,
        sys: &mut dyn OdeSystem,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        observer: &mut dyn FnMut(&dyn DenseStep),
    ) -> Result<()> {
        let lim = Limits {
            rtol: self.rtol,
            max_step: self.max_step,
            max_steps: self.max_steps,
        };
        self.driver.integrate(lim, sys, t0, t1, y, observer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sum(row: Row) -> f64 {
        row.iter().map(|&(_, a)| a).sum()
    }

    #[test]
    fn tableau_rows_sum_to_their_nodes() {
        // Row sums of an explicit Runge-Kutta tableau equal the nodes: sum_j a_ij = c_i.
        for (s, row) in A.iter().enumerate() {
            assert!(
                row.iter().all(|&(j, _)| j <= s),
                "stage {} is explicit",
                s + 2
            );
            assert!((sum(row) - C[s + 1]).abs() < 1e-14, "stage {}", s + 2);
        }
        for (s, row) in A_DENSE.iter().enumerate() {
            assert!(row.iter().all(|&(j, _)| j <= s + 12));
            assert!((sum(row) - C[s + 13]).abs() < 1e-14, "stage {}", s + 14);
        }
        // Both solutions are consistent; the error weights are a difference of two of them.
        assert!((sum(B) - 1.0).abs() < 1e-14);
        assert!((sum(BHH) - 1.0).abs() < 1e-14);
        assert!(sum(ER).abs() < 1e-14);
        // The dense output's finiteness check looks at row 4 of D, which weighs all three
        // dense-output stages.
        for s in 13..16 {
            assert!(
                D[0].iter().any(|&(j, d)| j == s && d != 0.0),
                "d_4,{}",
                s + 1
            );
        }
        // Second-order condition of the 8th-order weights: sum_j b_j c_j = 1/2.
        let bc: f64 = B.iter().map(|&(j, b)| b * C[j]).sum();
        assert!((bc - 0.5).abs() < 1e-14, "{bc}");
    }
}
