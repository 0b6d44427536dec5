//! Dormand–Prince 8(5,3): explicit Runge–Kutta method of order 8 with step-size control and a
//! continuous extension of order 7.
//!
//! This is the algorithm of Hairer's Fortran code DOP853 (Hairer, Nørsett & Wanner, *Solving
//! Ordinary Differential Equations I*, 2nd ed., 1993, Sec. II.10; coefficients of Dormand &
//! Prince, 1980), written from the published method for fixed-size stack state:
//!
//! * 12 stages per step, the last evaluation `f(t + h, y1)` is reused as the first stage of the
//!   next step (FSAL), so an accepted step costs 12 right-hand-side evaluations and a rejected
//!   one 11;
//! * local error from the combined 5th/3rd-order estimate, `sk = atol + rtol * max(|y0|, |y1|)`;
//! * step-size controller with safety factor 0.9, `h_new / h` in `[0.333, 6]`, exponent 1/8, no
//!   growth directly after a rejection;
//! * output times inside a step are served by the 7th-order dense output (three additional
//!   stages, evaluated lazily only for steps that contain an output time strictly inside them,
//!   i.e. +3 evaluations for such a step). Steps are never shortened to hit output times.
//!
//! **Breakpoints** are times where `f` is not smooth. A step never crosses one: it is clipped to
//! end exactly on it (the step's end time and the output there are exactly `t_b`). So that the
//! right-hand side sees the correct branch whatever it does at `t == t_b` itself, the evaluations
//! that close the step (stage 12 and the FSAL derivative used by that step's dense output) are
//! made at the largest float below `t_b`, and the derivative that opens the next step is
//! re-evaluated (one extra evaluation) at the smallest float above `t_b`.
//!
//! Evaluation count (exact, for a run that ends normally):
//! `rhs_evals = 1 + [h_init == 0] + 12 * steps + 11 * rejected + 3 * (steps with dense output)
//!  + (breakpoints in (t0, t_end))`.
//!
//! The stepping loop does not allocate: all work arrays are `[f64; N]` on the stack and the
//! tableau is stored as `const` sparse rows.

use super::{all_finite, check_output_times, OdeSystem, SolveError, SolveStats};

/// Settings of [`dop853`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dop853Options {
    /// Relative tolerance (> 0).
    pub rtol: f64,
    /// Absolute tolerance (> 0).
    pub atol: f64,
    /// Initial step; `0` selects it automatically (Hairer's `hinit`, one extra evaluation).
    pub h_init: f64,
    /// Largest step (> 0, `f64::INFINITY` allowed).
    pub h_max: f64,
    /// Floor of the adaptive step: a proposed step below it ends the run with
    /// [`SolveError::StepTooSmall`]. (Steps clipped to a breakpoint or to the end may be shorter.)
    pub h_min: f64,
    /// Budget of step attempts (accepted + rejected).
    pub max_steps: u64,
    /// Number of leading state components under error control (`usize::MAX`: all). Trailing
    /// components (quadratures such as an integrated impulse) ride along without steering the
    /// step size, so adding them leaves the steps of the others unchanged.
    pub n_err: usize,
}

impl Default for Dop853Options {
    fn default() -> Self {
        Self {
            rtol: 1e-10,
            atol: 1e-12,
            h_init: 0.0,
            h_max: f64::INFINITY,
            h_min: 1e-12,
            max_steps: 10_000_000,
            n_err: usize::MAX,
        }
    }
}

impl Dop853Options {
    fn validate<E>(&self) -> Result<(), SolveError<E>> {
        let bad = |reason: String| Err(SolveError::BadInput { reason });
        if !(self.rtol > 0.0 && self.rtol.is_finite()) {
            return bad(format!("rtol = {} must be finite and > 0", self.rtol));
        }
        if !(self.atol > 0.0 && self.atol.is_finite()) {
            return bad(format!("atol = {} must be finite and > 0", self.atol));
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return bad(format!("h_max = {} must be > 0", self.h_max));
        }
        if !(self.h_min >= 0.0 && self.h_min.is_finite()) {
            return bad(format!("h_min = {} must be finite and >= 0", self.h_min));
        }
        if self.h_min > self.h_max {
            return bad(format!("h_min = {} exceeds h_max = {}", self.h_min, self.h_max));
        }
        if !(self.h_init >= 0.0 && self.h_init.is_finite()) {
            return bad(format!("h_init = {} must be finite and >= 0", self.h_init));
        }
        if self.h_init > 0.0 && self.h_init < self.h_min {
            return bad(format!("h_init = {} is below h_min = {}", self.h_init, self.h_min));
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Tableau. Source: Hairer, Nørsett & Wanner (1993), Sec. II.10 / Dormand & Prince (1980), as
// published with the code DOP853. Stages are numbered from 0 here: stages 0..=11 are the 12
// stages of the method, stage 12 is f(t + h, y1) (FSAL, its row of `A` is `B`), stages 13..=15
// are the extra stages of the dense output. Rows are sparse lists `(j, a_ij)`.
// ---------------------------------------------------------------------------------------------

/// Number of stages including the FSAL stage and the three dense-output stages.
const NSTAGE: usize = 16;
/// Index of the FSAL stage `f(t + h, y1)`.
const FSAL: usize = 12;

type Row = &'static [(usize, f64)];

#[allow(clippy::excessive_precision)]
const C: [f64; NSTAGE] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510e+00,
    0.281649658092772603273242802490e+00,
    0.333333333333333333333333333333e+00,
    0.25e+00,
    0.307692307692307692307692307692e+00,
    0.651282051282051282051282051282e+00,
    0.6e+00,
    0.857142857142857142857142857142e+00,
    1.0,
    1.0,
    0.1e+00,
    0.2e+00,
    0.777777777777777777777777777778e+00,
];

/// 8th-order weights `b_i` (stages 0..=11; b_1..b_4 vanish).
#[allow(clippy::excessive_precision)]
const B: [(usize, f64); 8] = [
    (0, 5.42937341165687622380535766363e-2),
    (5, 4.45031289275240888144113950566e0),
    (6, 1.89151789931450038304281599044e0),
    (7, -5.8012039600105847814672114227e0),
    (8, 3.1116436695781989440891606237e-1),
    (9, -1.52160949662516078556178806805e-1),
    (10, 2.01365400804030348374776537501e-1),
    (11, 4.47106157277725905176885569043e-2),
];

/// Weights of the 3rd-order quadrature used in the error estimate (`bhh1`, `bhh2`, `bhh3`).
#[allow(clippy::excessive_precision)]
const BHH: [(usize, f64); 3] = [
    (0, 0.244094488188976377952755905512e+00),
    (8, 0.733846688281611857341361741547e+00),
    (11, 0.220588235294117647058823529412e-01),
];

/// Difference between the 8th-order weights and the embedded 5th-order ones (`er1 .. er12`).
#[allow(clippy::excessive_precision)]
const ER: [(usize, f64); 8] = [
    (0, 0.1312004499419488073250102996e-01),
    (5, -0.1225156446376204440720569753e+01),
    (6, -0.4957589496572501915214079952e+00),
    (7, 0.1664377182454986536961530415e+01),
    (8, -0.3503288487499736816886487290e+00),
    (9, 0.3341791187130174790297318841e+00),
    (10, 0.8192320648511571246570742613e-01),
    (11, -0.2235530786388629525884427845e-01),
];

/// Coupling coefficients `a_ij`, row `i` for stage `i`.
#[allow(clippy::excessive_precision)]
const A: [Row; NSTAGE] = [
    &[],
    &[(0, 5.26001519587677318785587544488e-2)],
    &[(0, 1.97250569845378994544595329183e-2), (1, 5.91751709536136983633785987549e-2)],
    &[(0, 2.95875854768068491816892993775e-2), (2, 8.87627564304205475450678981324e-2)],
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
    &B,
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

/// Dense-output coefficients `d_4j .. d_7j` (the higher terms of the continuous extension).
#[allow(clippy::excessive_precision)]
const D: [[(usize, f64); 12]; 4] = [
    [
        (0, -0.84289382761090128651353491142e+01),
        (5, 0.56671495351937776962531783590e+00),
        (6, -0.30689499459498916912797304727e+01),
        (7, 0.23846676565120698287728149680e+01),
        (8, 0.21170345824450282767155149946e+01),
        (9, -0.87139158377797299206789907490e+00),
        (10, 0.22404374302607882758541771650e+01),
        (11, 0.63157877876946881815570249290e+00),
        (12, -0.88990336451333310820698117400e-01),
        (13, 0.18148505520854727256656404962e+02),
        (14, -0.91946323924783554000451984436e+01),
        (15, -0.44360363875948939664310572000e+01),
    ],
    [
        (0, 0.10427508642579134603413151009e+02),
        (5, 0.24228349177525818288430175319e+03),
        (6, 0.16520045171727028198505394887e+03),
        (7, -0.37454675472269020279518312152e+03),
        (8, -0.22113666853125306036270938578e+02),
        (9, 0.77334326684722638389603898808e+01),
        (10, -0.30674084731089398182061213626e+02),
        (11, -0.93321305264302278729567221706e+01),
        (12, 0.15697238121770843886131091075e+02),
        (13, -0.31139403219565177677282850411e+02),
        (14, -0.93529243588444783865713862664e+01),
        (15, 0.35816841486394083752465898540e+02),
    ],
    [
        (0, 0.19985053242002433820987653617e+02),
        (5, -0.38703730874935176555105901742e+03),
        (6, -0.18917813819516756882830838328e+03),
        (7, 0.52780815920542364900561016686e+03),
        (8, -0.11573902539959630126141871134e+02),
        (9, 0.68812326946963000169666922661e+01),
        (10, -0.10006050966910838403183860980e+01),
        (11, 0.77771377980534432092869265740e+00),
        (12, -0.27782057523535084065932004339e+01),
        (13, -0.60196695231264120758267380846e+02),
        (14, 0.84320405506677161018159903784e+02),
        (15, 0.11992291136182789328035130030e+02),
    ],
    [
        (0, -0.25693933462703749003312586129e+02),
        (5, -0.15418974869023643374053993627e+03),
        (6, -0.23152937917604549567536039109e+03),
        (7, 0.35763911791061412378285349910e+03),
        (8, 0.93405324183624310003907691704e+02),
        (9, -0.37458323136451633156875139351e+02),
        (10, 0.10409964950896230045147246184e+03),
        (11, 0.29840293426660503123344363579e+02),
        (12, -0.43533456590011143754432175058e+02),
        (13, 0.96324553959188282948394950600e+02),
        (14, -0.39177261675615439165231486172e+02),
        (15, -0.14972683625798562581422125276e+03),
    ],
];

// Step-size controller (DOP853 defaults, beta = 0).
/// Safety factor.
const SAFE: f64 = 0.9;
/// Lower bound of `h_new / h`.
const FAC1: f64 = 0.333;
/// Upper bound of `h_new / h`.
const FAC2: f64 = 6.0;
/// Exponent `1 / (q + 1)` with `q = 7`.
const EXPO: f64 = 1.0 / 8.0;
/// A step that would end within this factor of a stop (breakpoint or end) is stretched to it.
const STRETCH: f64 = 1.01;

/// Stage derivatives `k_0 .. k_15`.
type Stages<const N: usize> = [[f64; N]; NSTAGE];

/// `out = y + h * sum_j w_j k_j`.
#[inline]
fn combine<const N: usize>(y: &[f64; N], h: f64, row: Row, k: &Stages<N>, out: &mut [f64; N]) {
    for (i, o) in out.iter_mut().enumerate() {
        let s: f64 = row.iter().map(|&(j, a)| a * k[j][i]).sum();
        *o = y[i] + h * s;
    }
}

/// Largest float strictly below `x` (finite `x`).
fn prev_float(x: f64) -> f64 {
    if x > 0.0 {
        f64::from_bits(x.to_bits() - 1)
    } else if x < 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        -f64::from_bits(1)
    }
}

/// Smallest float strictly above `x` (finite `x`).
fn next_float(x: f64) -> f64 {
    -prev_float(-x)
}

/// Hairer's combined 5th/3rd-order error estimate of the step `y -> y_new` (scaled so that a step
/// is acceptable when the result is <= 1). Non-finite input yields a non-finite result.
fn error_norm<const N: usize>(y: &[f64; N], y_new: &[f64; N], k: &Stages<N>, h: f64, opts: &Dop853Options) -> f64 {
    let m = N.min(opts.n_err);
    if m == 0 {
        return 0.0;
    }
    let (mut e3, mut e5) = (0.0, 0.0);
    for i in 0..m {
        let sk = opts.atol + opts.rtol * y[i].abs().max(y_new[i].abs());
        let b: f64 = B.iter().map(|&(j, w)| w * k[j][i]).sum();
        let bhh: f64 = BHH.iter().map(|&(j, w)| w * k[j][i]).sum();
        let er: f64 = ER.iter().map(|&(j, w)| w * k[j][i]).sum();
        e3 += ((b - bhh) / sk).powi(2);
        e5 += (er / sk).powi(2);
    }
    let mut deno = e5 + 0.01 * e3;
    if deno <= 0.0 {
        deno = 1.0;
    }
    h.abs() * e5 * (1.0 / (m as f64 * deno)).sqrt()
}

/// Hairer's automatic initial step (`hinit` of DOP853, order 8). Costs one evaluation.
/// `span` is the distance to the first stop; the trial point stays within half of it.
fn initial_step<const N: usize, S: OdeSystem<N>>(
    sys: &mut S,
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    span: f64,
    opts: &Dop853Options,
    stats: &mut SolveStats,
) -> Result<f64, SolveError<S::Error>> {
    let sk = |i: usize| opts.atol + opts.rtol * y[i].abs();
    let m = N.min(opts.n_err);
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..m {
        dnf += (f0[i] / sk(i)).powi(2);
        dny += (y[i] / sk(i)).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 { 1e-6 } else { (dny / dnf).sqrt() * 0.01 };
    h = h.min(opts.h_max).min(0.5 * span);
    let mut y1 = [0.0; N];
    for i in 0..N {
        y1[i] = y[i] + h * f0[i];
    }
    let mut f1 = [0.0; N];
    sys.rhs(t + h, &y1, &mut f1).map_err(|source| SolveError::Rhs { t, source })?;
    stats.rhs_evals += 1;
    let mut der2 = 0.0;
    for i in 0..m {
        der2 += ((f1[i] - f0[i]) / sk(i)).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if !der12.is_finite() {
        h * 1e-3
    } else if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(EXPO)
    };
    Ok((100.0 * h).min(h1).min(opts.h_max))
}

/// Coefficients `r_1 .. r_8` of the continuous extension on the current step.
type Dense<const N: usize> = [[f64; N]; 8];

/// Evaluate the three extra stages and fill the coefficients of the 7th-order continuous
/// extension of the step `(t, y) -> (t + h, y_new)`. `k[0..=12]` must hold the step's stages
/// (`k[12] = f(t + h, y_new)`).
#[allow(clippy::too_many_arguments)]
fn prepare_dense<const N: usize, S: OdeSystem<N>>(
    sys: &mut S,
    t: f64,
    h: f64,
    t_hi: f64,
    y: &[f64; N],
    y_new: &[f64; N],
    k: &mut Stages<N>,
    cont: &mut Dense<N>,
    stats: &mut SolveStats,
) -> Result<(), SolveError<S::Error>> {
    let mut ytmp = [0.0; N];
    for s in FSAL + 1..NSTAGE {
        combine(y, h, A[s], k, &mut ytmp);
        let ts = (t + C[s] * h).min(t_hi);
        sys.rhs(ts, &ytmp, &mut k[s]).map_err(|source| SolveError::Rhs { t, source })?;
        stats.rhs_evals += 1;
        if !all_finite(&k[s]) {
            return Err(SolveError::NonFinite { t });
        }
    }
    for i in 0..N {
        let ydiff = y_new[i] - y[i];
        let bspl = h * k[0][i] - ydiff;
        cont[0][i] = y[i];
        cont[1][i] = ydiff;
        cont[2][i] = bspl;
        cont[3][i] = ydiff - h * k[FSAL][i] - bspl;
        for (m, row) in D.iter().enumerate() {
            let s: f64 = row.iter().map(|&(j, d)| d * k[j][i]).sum();
            cont[4 + m][i] = h * s;
        }
    }
    Ok(())
}

/// Value of the continuous extension at `theta = (t - t_step) / h` in `[0, 1]`.
fn eval_dense<const N: usize>(cont: &Dense<N>, theta: f64, out: &mut [f64; N]) {
    let th1 = 1.0 - theta;
    for (i, o) in out.iter_mut().enumerate() {
        let mut v = cont[7][i];
        for m in (1..7).rev() {
            // Alternating factors theta, 1 - theta from the innermost term outwards.
            v = cont[m][i] + if m % 2 == 0 { theta } else { th1 } * v;
        }
        *o = cont[0][i] + theta * v;
    }
}

fn check_breakpoints<E>(breakpoints: &[f64]) -> Result<(), SolveError<E>> {
    if let Some(b) = breakpoints.iter().find(|b| b.is_nan()) {
        return Err(SolveError::BadInput { reason: format!("breakpoint {b} is not a number") });
    }
    for w in breakpoints.windows(2) {
        if w[1] < w[0] {
            return Err(SolveError::BadInput {
                reason: format!("breakpoints must be sorted ({} then {})", w[0], w[1]),
            });
        }
    }
    Ok(())
}

/// Integrate `sys` from `output_times[0]` to the last output time with the adaptive
/// Dormand–Prince 8(5,3) method, calling `on_output(t, y)` at every output time (including the
/// first) with `t` exactly the requested value.
///
/// `breakpoints` (sorted; values outside `(t0, t_end)` are ignored) are times where the
/// right-hand side is not smooth: steps end exactly on them and the derivative is re-evaluated
/// just after them (see the module documentation).
///
/// Errors: invalid options or times give [`SolveError::BadInput`]; a step proposal below
/// `opts.h_min` (or below the resolution of `t`) gives [`SolveError::StepTooSmall`]; more than
/// `opts.max_steps` attempts give [`SolveError::MaxSteps`]; a non-finite accepted state or
/// derivative gives [`SolveError::NonFinite`]. A non-finite stage or error estimate only rejects
/// the step and shrinks it.
///
/// Longer than the crate's ~80-line guide on purpose: it is one step loop (stage evaluation,
/// error norm, step-size controller, breakpoint landing, dense output to the requested times)
/// whose state is shared by every part; split into functions it would pass a dozen mutable
/// values between them and hide the algorithm's order.
pub fn dop853<const N: usize, S, F>(
    sys: &mut S,
    y0: [f64; N],
    output_times: &[f64],
    breakpoints: &[f64],
    opts: &Dop853Options,
    mut on_output: F,
) -> Result<SolveStats, SolveError<S::Error>>
where
    S: OdeSystem<N>,
    F: FnMut(f64, &[f64; N]) -> Result<(), S::Error>,
{
    opts.validate()?;
    let t0 = *output_times.first().ok_or_else(|| SolveError::BadInput { reason: "no output times".into() })?;
    check_output_times(t0, output_times)?;
    check_breakpoints(breakpoints)?;
    if !t0.is_finite() {
        return Err(SolveError::BadInput { reason: format!("t0 = {t0} is not finite") });
    }
    let t_end = output_times[output_times.len() - 1];
    let mut stats = SolveStats::default();
    if !all_finite(&y0) {
        return Err(SolveError::NonFinite { t: t0 });
    }
    on_output(t0, &y0).map_err(|source| SolveError::Output { t: t0, source })?;
    if output_times.len() == 1 {
        return Ok(stats);
    }

    let mut k: Stages<N> = [[0.0; N]; NSTAGE];
    let mut cont: Dense<N> = [[0.0; N]; 8];
    let mut y = y0;
    let mut y_new = [0.0; N];
    let mut ytmp = [0.0; N];
    let mut t = t0;
    let mut bp = 0usize;
    let mut out = 1usize;

    sys.rhs(t, &y, &mut k[0]).map_err(|source| SolveError::Rhs { t, source })?;
    stats.rhs_evals += 1;
    if !all_finite(&k[0]) {
        return Err(SolveError::NonFinite { t });
    }
    // Next stop after `t`: the first breakpoint in (t, t_end), or t_end.
    let next_stop = |t: f64, bp: &mut usize| -> (f64, bool) {
        while *bp < breakpoints.len() && breakpoints[*bp] <= t {
            *bp += 1;
        }
        match breakpoints.get(*bp) {
            Some(&b) if b < t_end => (b, true),
            _ => (t_end, false),
        }
    };
    let mut h = if opts.h_init > 0.0 {
        opts.h_init.min(opts.h_max)
    } else {
        let (stop, _) = next_stop(t, &mut bp);
        initial_step(sys, t, &y, &k[0], stop - t, opts, &mut stats)?.max(opts.h_min)
    };
    let mut last_rejected = false;

    while t < t_end {
        let (t_stop, at_bp) = next_stop(t, &mut bp);
        if stats.steps + stats.rejected >= opts.max_steps {
            return Err(SolveError::MaxSteps { t, max_steps: opts.max_steps });
        }
        sys.poll().map_err(|source| SolveError::Rhs { t, source })?;
        if h.is_nan() || h < opts.h_min || t + 0.1 * h <= t {
            return Err(SolveError::StepTooSmall { t, h, h_min: opts.h_min });
        }
        let gap = t_stop - t;
        let reach = gap <= STRETCH * h && gap <= opts.h_max;
        let hs = if reach { gap } else { h };
        let t_new = if reach { t_stop } else { t + hs };
        // Evaluations that belong to a step ending on a breakpoint stay strictly before it.
        let t_hi = if reach && at_bp { prev_float(t_stop) } else { t_new };

        // Stages 1..=11.
        let mut finite = true;
        for s in 1..FSAL {
            combine(&y, hs, A[s], &k, &mut ytmp);
            let ts = if s == FSAL - 1 { t_hi } else { (t + C[s] * hs).min(t_hi) };
            sys.rhs(ts, &ytmp, &mut k[s]).map_err(|source| SolveError::Rhs { t, source })?;
            stats.rhs_evals += 1;
            if !all_finite(&k[s]) {
                finite = false;
                break;
            }
        }
        let err = if finite {
            combine(&y, hs, &B, &k, &mut y_new);
            error_norm(&y, &y_new, &k, hs, opts)
        } else {
            f64::INFINITY
        };

        if err.is_nan() || err > 1.0 {
            stats.rejected += 1;
            last_rejected = true;
            let fac11 = if err.is_nan() { f64::INFINITY } else { err.powf(EXPO) };
            h = hs / (1.0 / FAC1).min(fac11 / SAFE);
            continue;
        }

        // Accepted.
        if !all_finite(&y_new) {
            return Err(SolveError::NonFinite { t });
        }
        stats.steps += 1;
        sys.rhs(t_hi, &y_new, &mut k[FSAL]).map_err(|source| SolveError::Rhs { t, source })?;
        stats.rhs_evals += 1;
        if !all_finite(&k[FSAL]) {
            return Err(SolveError::NonFinite { t: t_new });
        }

        let mut dense_ready = false;
        while out < output_times.len() && output_times[out] <= t_new {
            let to = output_times[out];
            let res = if to < t_new {
                if !dense_ready {
                    prepare_dense(sys, t, hs, t_hi, &y, &y_new, &mut k, &mut cont, &mut stats)?;
                    dense_ready = true;
                }
                eval_dense(&cont, (to - t) / hs, &mut ytmp);
                on_output(to, &ytmp)
            } else {
                on_output(to, &y_new)
            };
            res.map_err(|source| SolveError::Output { t: to, source })?;
            out += 1;
        }

        let fac11 = err.powf(EXPO);
        let fac = (1.0 / FAC2).max((1.0 / FAC1).min(fac11 / SAFE));
        let mut h_next = (hs / fac).min(opts.h_max);
        if last_rejected {
            h_next = h_next.min(hs);
        }
        if reach {
            // The step was clipped to a stop: do not let the clipping shrink the next step.
            h_next = h_next.max(h);
        }
        h = h_next;
        last_rejected = false;

        t = t_new;
        y = y_new;
        k[0] = k[FSAL];
        if reach && at_bp {
            // The right-hand side just after the breakpoint may differ from its left limit.
            sys.rhs(next_float(t), &y, &mut k[0]).map_err(|source| SolveError::Rhs { t, source })?;
            stats.rhs_evals += 1;
            if !all_finite(&k[0]) {
                return Err(SolveError::NonFinite { t });
            }
        }
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    // ----------------------------------------------------------------------------- tableau ---

    /// Dense 16x16 matrix of the sparse rows.
    fn dense_a() -> [[f64; NSTAGE]; NSTAGE] {
        let mut a = [[0.0; NSTAGE]; NSTAGE];
        for (i, row) in A.iter().enumerate() {
            for &(j, v) in row.iter() {
                assert!(j < i, "A is not strictly lower triangular at ({i}, {j})");
                a[i][j] = v;
            }
        }
        a
    }

    fn weights(w: &[(usize, f64)]) -> [f64; NSTAGE] {
        let mut v = [0.0; NSTAGE];
        for &(j, x) in w {
            v[j] = x;
        }
        v
    }

    fn matvec(a: &[[f64; NSTAGE]; NSTAGE], x: &[f64; NSTAGE]) -> [f64; NSTAGE] {
        let mut r = [0.0; NSTAGE];
        for i in 0..NSTAGE {
            r[i] = (0..NSTAGE).map(|j| a[i][j] * x[j]).sum();
        }
        r
    }

    fn dot(x: &[f64; NSTAGE], y: &[f64; NSTAGE]) -> f64 {
        x.iter().zip(y).map(|(a, b)| a * b).sum()
    }

    fn cpow(q: i32) -> [f64; NSTAGE] {
        C.map(|c| c.powi(q))
    }

    fn factorial(n: u32) -> f64 {
        (1..=n).map(f64::from).product()
    }

    /// Evaluate the conditions of the trees `[tau^m, A^j c^(q-1)]` (root with `m` leaves and a
    /// chain of `j` nodes whose top carries `q - 1` leaves; `j = 0` gives the bushy tree) up to
    /// `order` for weights `w`, against `theta^order / gamma` (`theta = 1` for the step itself).
    /// Returns the largest deviation.
    fn tree_family_defect(w: &[f64; NSTAGE], order: u32, theta: f64) -> f64 {
        let a = dense_a();
        let mut worst: f64 = 0.0;
        for p in 1..=order {
            for j in 0..p {
                for q in 1..=(p - j) {
                    if j == 0 && q > 1 {
                        continue; // bushy trees are covered by q = 1
                    }
                    let m = p - j - q; // leaves on the root (for j = 0: p - 1 leaves)
                    let (phi, gamma) = if j == 0 {
                        (cpow(p as i32 - 1), f64::from(p))
                    } else {
                        let mut v = cpow(q as i32 - 1);
                        for _ in 0..j {
                            v = matvec(&a, &v);
                        }
                        let cm = cpow(m as i32);
                        let mut phi = [0.0; NSTAGE];
                        for i in 0..NSTAGE {
                            phi[i] = cm[i] * v[i];
                        }
                        let chain = factorial(j + q - 1) / factorial(q - 1);
                        (phi, f64::from(p) * chain)
                    };
                    let d = (dot(w, &phi) - theta.powi(p as i32) / gamma).abs();
                    worst = worst.max(d);
                }
            }
        }
        worst
    }

    #[test]
    fn row_sums_equal_nodes() {
        for (i, row) in A.iter().enumerate() {
            let s: f64 = row.iter().map(|&(_, a)| a).sum();
            assert!((s - C[i]).abs() < 1e-14, "row {i}: sum {s} vs c = {}", C[i]);
        }
    }

    #[test]
    fn eighth_order_conditions() {
        let b = weights(&B);
        // sum b c^(k-1) = 1/k, k = 1..8
        for k in 1..=8 {
            let s = dot(&b, &cpow(k - 1));
            assert!((s - 1.0 / f64::from(k)).abs() < 1e-14, "quadrature k = {k}: {s}");
        }
        let a = dense_a();
        let ac = matvec(&a, &C);
        // Some named conditions.
        assert!((dot(&b, &ac) - 1.0 / 6.0).abs() < 1e-14);
        let aac = matvec(&a, &ac);
        assert!((dot(&b, &aac) - 1.0 / 24.0).abs() < 1e-14);
        let mut ac_sq = [0.0; NSTAGE];
        for i in 0..NSTAGE {
            ac_sq[i] = ac[i] * ac[i];
        }
        assert!((dot(&b, &ac_sq) - 1.0 / 20.0).abs() < 1e-14);
        // Whole family of trees [tau^m, A^j c^(q-1)] up to order 8.
        let d = tree_family_defect(&b, 8, 1.0);
        assert!(d < 1e-14, "order-8 defect {d}");
        // A genuinely 7th/8th-order-only condition must not hold for a perturbed b.
        let mut bad = b;
        bad[6] += 1e-9;
        bad[7] -= 1e-9;
        assert!(tree_family_defect(&bad, 8, 1.0) > 1e-12);
    }

    #[test]
    fn error_estimator_weights() {
        // bhh: a 3-point quadrature exact for polynomials of degree 2.
        let bhh = weights(&BHH);
        for k in 1..=3 {
            let s = dot(&bhh, &cpow(k - 1));
            assert!((s - 1.0 / f64::from(k)).abs() < 1e-14, "bhh k = {k}: {s}");
        }
        // er = b - b5 with an embedded method of order 5: all conditions up to order 5 vanish.
        let er = weights(&ER);
        let a = dense_a();
        let mut worst: f64 = 0.0;
        for k in 0..5 {
            worst = worst.max(dot(&er, &cpow(k)).abs());
        }
        let ac = matvec(&a, &C);
        worst = worst.max(dot(&er, &ac).abs());
        worst = worst.max(dot(&er, &matvec(&a, &ac)).abs());
        worst = worst.max(dot(&er, &matvec(&a, &cpow(2))).abs());
        assert!(worst < 1e-13, "er defect {worst}");
        // ... but it is not identically zero (the estimate measures something).
        assert!(dot(&er, &cpow(5)).abs() > 1e-6);
    }

    /// Continuous weights b_i(theta) of the dense output (expanding `eval_dense`).
    fn dense_weights(theta: f64) -> [f64; NSTAGE] {
        let b = weights(&B);
        let th1 = 1.0 - theta;
        let d: Vec<[f64; NSTAGE]> = D.iter().map(|r| weights(r)).collect();
        let mut w = [0.0; NSTAGE];
        for i in 0..NSTAGE {
            let e0 = if i == 0 { 1.0 } else { 0.0 };
            let e12 = if i == FSAL { 1.0 } else { 0.0 };
            let r2 = b[i];
            let r3 = e0 - b[i];
            let r4 = b[i] - e12 - r3;
            w[i] = theta
                * (r2
                    + th1
                        * (r3
                            + theta * (r4 + th1 * (d[0][i] + theta * (d[1][i] + th1 * (d[2][i] + theta * d[3][i]))))));
        }
        w
    }

    #[test]
    fn dense_output_has_order_seven() {
        for &theta in &[0.0, 0.13, 0.37, 0.5, 0.81, 1.0] {
            let w = dense_weights(theta);
            let d = tree_family_defect(&w, 7, theta);
            assert!(d < 1e-12, "theta = {theta}: order-7 defect {d}");
        }
        // And the weights at theta = 1 are those of the step.
        let w1 = dense_weights(1.0);
        let b = weights(&B);
        for i in 0..NSTAGE {
            assert!((w1[i] - b[i]).abs() < 1e-12);
        }
    }

    // ----------------------------------------------------------------------------- systems ---

    struct Harmonic;
    impl OdeSystem<2> for Harmonic {
        type Error = ();
        fn rhs(&mut self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) -> Result<(), ()> {
            dy[0] = y[1];
            dy[1] = -y[0];
            Ok(())
        }
    }

    struct Decay;
    impl OdeSystem<1> for Decay {
        type Error = ();
        fn rhs(&mut self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
            dy[0] = -y[0];
            Ok(())
        }
    }

    /// y' = cos(t) y, y = exp(sin t).
    struct ExpSin;
    impl OdeSystem<1> for ExpSin {
        type Error = ();
        fn rhs(&mut self, t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
            dy[0] = t.cos() * y[0];
            Ok(())
        }
    }

    /// Counts and records every evaluation.
    struct Counting<S> {
        inner: S,
        ts: Vec<f64>,
    }
    impl<const N: usize, S: OdeSystem<N>> OdeSystem<N> for Counting<S> {
        type Error = S::Error;
        fn rhs(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> Result<(), S::Error> {
            self.ts.push(t);
            self.inner.rhs(t, y, dy)
        }
    }
    fn counting<S>(inner: S) -> Counting<S> {
        Counting { inner, ts: Vec::new() }
    }

    fn grid(t_end: f64, dt: f64) -> Vec<f64> {
        let n = (t_end / dt).round() as usize;
        (0..=n).map(|i| i as f64 * dt).collect()
    }

    fn opts(rtol: f64, atol: f64) -> Dop853Options {
        Dop853Options { rtol, atol, ..Default::default() }
    }

    /// Run and collect the outputs.
    fn run<const N: usize, S: OdeSystem<N>>(
        sys: &mut S,
        y0: [f64; N],
        times: &[f64],
        bps: &[f64],
        o: &Dop853Options,
    ) -> (SolveStats, Vec<(f64, [f64; N])>)
    where
        S::Error: std::fmt::Debug,
    {
        let mut outs = Vec::new();
        let st = dop853(sys, y0, times, bps, o, |t, y| {
            outs.push((t, *y));
            Ok(())
        })
        .unwrap();
        (st, outs)
    }

    // ---------------------------------------------------------------------------- accuracy ---

    #[test]
    fn harmonic_oscillator_ten_periods() {
        let t_end = 20.0 * std::f64::consts::PI;
        let mut times = grid(62.8, 0.1);
        times.push(t_end);
        let (st, outs) = run(&mut Harmonic, [1.0, 0.0], &times, &[], &opts(1e-12, 1e-14));
        assert_eq!(outs.len(), times.len());
        let mut worst: f64 = 0.0;
        for ((t, y), &tr) in outs.iter().zip(&times) {
            assert_eq!(t.to_bits(), tr.to_bits(), "output time must be exact");
            worst = worst.max((y[0] - t.cos()).abs()).max((y[1] + t.sin()).abs());
        }
        assert!(worst < 1e-10, "max error {worst:e} ({st:?})");
    }

    #[test]
    fn exponential_decay() {
        let times = grid(10.0, 0.1);
        let (_, outs) = run(&mut Decay, [1.0], &times, &[], &opts(1e-12, 1e-14));
        assert_eq!(outs.len(), times.len());
        for (t, y) in &outs {
            let ex = (-t).exp();
            assert!((y[0] - ex).abs() < 1e-10, "t = {t}: {} vs {ex}", y[0]);
        }
    }

    /// Times at which the accepted steps of a run without breakpoints end (step sequences do
    /// not depend on the output times). An accepted step ending at `t` evaluates stage 12 and
    /// the FSAL derivative both at `t`, consecutively; nothing else produces such a pair.
    fn step_ends<const N: usize, S: OdeSystem<N>>(sys: S, y0: [f64; N], t_end: f64, o: &Dop853Options) -> Vec<f64>
    where
        S::Error: std::fmt::Debug,
    {
        let mut rec = counting(sys);
        let (st, _) = run(&mut rec, y0, &[0.0, t_end], &[], o);
        let mut ends = vec![0.0];
        for w in rec.ts.windows(2) {
            if w[0].to_bits() == w[1].to_bits() && w[0] > *ends.last().unwrap() {
                ends.push(w[0]);
            }
        }
        assert_eq!(ends.len() as u64 - 1, st.steps);
        assert_eq!(ends.last().unwrap().to_bits(), t_end.to_bits());
        ends
    }

    /// Max error over the step ends and over a grid of spacing 0.01, with the number of steps.
    fn endpoint_and_grid_errors<const N: usize, S: OdeSystem<N>>(
        mut mk: impl FnMut() -> S,
        y0: [f64; N],
        exact: impl Fn(f64) -> [f64; N],
        t_end: f64,
        o: &Dop853Options,
    ) -> (f64, f64, u64)
    where
        S::Error: std::fmt::Debug,
    {
        let err = |t: f64, y: &[f64; N]| {
            let ex = exact(t);
            (0..N).map(|i| (y[i] - ex[i]).abs()).fold(0.0, f64::max)
        };
        let ends = step_ends(mk(), y0, t_end, o);
        let (st_end, outs) = run(&mut mk(), y0, &ends, &[], o);
        // Outputs only at step ends: no step needed its dense output.
        assert_eq!(st_end.rhs_evals, 2 + 12 * st_end.steps + 11 * st_end.rejected);
        let e_end = outs.iter().map(|(t, y)| err(*t, y)).fold(0.0, f64::max);
        let (st_grid, outs) = run(&mut mk(), y0, &grid(t_end, 0.01), &[], o);
        assert_eq!(st_grid.steps, st_end.steps);
        let e_grid = outs.iter().map(|(t, y)| err(*t, y)).fold(0.0, f64::max);
        (e_end, e_grid, st_end.steps)
    }

    #[test]
    fn error_is_roughly_proportional_to_tolerance() {
        let tols = [1e-6, 1e-8, 1e-10, 1e-12];
        let mut errs = vec![];
        let mut steps = vec![];
        for &tol in &tols {
            let (e, _, n) = endpoint_and_grid_errors(|| ExpSin, [1.0], |t| [t.sin().exp()], 10.0, &opts(tol, tol));
            assert!(e < 100.0 * tol && e > tol / 100.0, "tol {tol:e}: error {e:e}");
            errs.push(e);
            steps.push(n);
        }
        // Six decades of tolerance buy at least three decades of accuracy ...
        assert!(errs[3] < 1e-3 * errs[0], "{errs:?}");
        // ... with the step count of an 8th-order method: ~ tol^(-1/8), i.e. x1.78 per two
        // decades (a low-order method would need far more).
        for w in steps.windows(2) {
            let r = w[1] as f64 / w[0] as f64;
            assert!(r > 1.3 && r < 2.5, "step counts {steps:?}");
        }
    }

    #[test]
    fn dense_output_is_as_accurate_as_steps() {
        // Harmonic oscillator over 10 s: grid error within 10x tol and 10x the step-end error.
        for &tol in &[1e-8, 1e-10, 1e-12] {
            let exact = |t: f64| [t.cos(), -t.sin()];
            let (e_end, e_grid, _) = endpoint_and_grid_errors(|| Harmonic, [1.0, 0.0], exact, 10.0, &opts(tol, tol));
            assert!(e_end < 10.0 * tol, "tol {tol:e}: step-end error {e_end:e}");
            assert!(e_grid < 10.0 * tol, "tol {tol:e}: dense error {e_grid:e}");
            assert!(e_grid < 10.0 * e_end, "tol {tol:e}: dense {e_grid:e} vs ends {e_end:e}");
        }
        // exp(sin t) is a harder case for the interpolant: its error reaches some 20-90x tol
        // (the same as SciPy's DOP853 dense output), still far below a low-order interpolant.
        let tol = 1e-10;
        let (e_end, e_grid, _) = endpoint_and_grid_errors(|| ExpSin, [1.0], |t| [t.sin().exp()], 10.0, &opts(tol, tol));
        assert!(e_end < 10.0 * tol, "step-end error {e_end:e}");
        assert!(e_grid < 100.0 * tol, "dense error {e_grid:e}");

        // The grid does not change the steps: same steps, bit-identical final state, and every
        // step (all contain grid points here) paid exactly 3 extra evaluations.
        let (st, outs) = run(&mut ExpSin, [1.0], &grid(10.0, 0.01), &[], &opts(tol, tol));
        let (st2, outs2) = run(&mut ExpSin, [1.0], &[0.0, 10.0], &[], &opts(tol, tol));
        assert_eq!((st.steps, st.rejected), (st2.steps, st2.rejected));
        assert_eq!(outs.last().unwrap().1[0].to_bits(), outs2[1].1[0].to_bits());
        assert_eq!(st.rhs_evals, st2.rhs_evals + 3 * st.steps);
    }

    #[test]
    fn dense_output_local_order() {
        // One step of size h, interpolated at 0.37 h: local error O(h^8).
        let mut errs = vec![];
        for &h in &[0.4, 0.2] {
            let o = Dop853Options { rtol: 1e-2, atol: 1e-2, h_init: h, ..Default::default() };
            let (st, outs) = run(&mut ExpSin, [1.0], &[0.0, 0.37 * h, h], &[], &o);
            assert_eq!((st.steps, st.rejected), (1, 0));
            let t = outs[1].0;
            errs.push((outs[1].1[0] - t.sin().exp()).abs());
        }
        let p = (errs[0] / errs[1]).log2();
        assert!(p > 7.3, "dense-output local order {p} ({errs:?})");
    }

    // -------------------------------------------------------------------------- breakpoints ---

    /// y' = 1 before KINK, -2 after; `left_closed` selects the branch at t == KINK itself.
    struct Kink {
        ts: Vec<f64>,
        left_closed: bool,
    }
    const KINK: f64 = 1.234;
    impl OdeSystem<1> for Kink {
        type Error = ();
        fn rhs(&mut self, t: f64, _y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
            self.ts.push(t);
            let before = if self.left_closed { t <= KINK } else { t < KINK };
            dy[0] = if before { 1.0 } else { -2.0 };
            Ok(())
        }
    }

    fn kink_exact(t: f64) -> f64 {
        if t < KINK {
            t
        } else {
            KINK - 2.0 * (t - KINK)
        }
    }

    #[test]
    fn prev_and_next_float_are_adjacent() {
        for &x in &[KINK, -3.5, 1e-300, 0.0, 2.5, 7.5] {
            let (p, n) = (prev_float(x), next_float(x));
            assert!(p < x && x < n);
            assert!((x - p) <= f64::EPSILON * x.abs().max(f64::MIN_POSITIVE));
            assert!((n - x) <= f64::EPSILON * x.abs().max(f64::MIN_POSITIVE));
            assert_eq!(next_float(p), x);
            assert_eq!(prev_float(n), x);
        }
    }

    #[test]
    fn steps_end_on_breakpoints() {
        let times = [0.0, 0.5, 1.0, 1.2, KINK, 1.3, 1.7, 2.0];
        let bps = [-1.0, 0.0, KINK, 2.0, 3.0];
        for left_closed in [false, true] {
            let mut sys = Kink { ts: vec![], left_closed };
            let (st, outs) = run(&mut sys, [0.0], &times, &bps, &Dop853Options::default());
            for (t, y) in &outs {
                let ex = kink_exact(*t);
                assert!((y[0] - ex).abs() < 1e-13, "t = {t}: {} vs {ex}", y[0]);
            }
            // A step ends exactly on KINK: its output there is the step's end value, exact.
            assert_eq!(outs[4].0.to_bits(), KINK.to_bits());
            // The closing evaluations of that step sit just below KINK, the re-evaluation just
            // above; no evaluation is at KINK itself, and the times split cleanly around it.
            let ts = &sys.ts;
            let split = ts.iter().position(|&t| t > KINK).unwrap();
            assert!(ts[..split].iter().all(|&t| t < KINK));
            assert!(ts[split..].iter().all(|&t| t > KINK));
            assert!(ts[..split].iter().any(|&t| t.to_bits() == prev_float(KINK).to_bits()));
            assert_eq!(ts[split].to_bits(), next_float(KINK).to_bits());
            assert_eq!(st.rhs_evals, ts.len() as u64);
            // Formula: 2 + 12 s + 11 r + 1 (one breakpoint in (0, 2)) + 3 per step with dense
            // output (at most the 5 outputs strictly inside steps).
            let extra = st.rhs_evals - (2 + 12 * st.steps + 11 * st.rejected + 1);
            assert!(extra % 3 == 0 && extra <= 15, "{st:?}");
        }
    }

    #[test]
    fn breakpoint_matters() {
        // Without the breakpoint the kink is stepped over: not exact, and more work.
        let o = Dop853Options::default();
        let (st_bp, outs) = run(&mut Kink { ts: vec![], left_closed: false }, [0.0], &[0.0, 2.0], &[KINK], &o);
        assert!((outs[1].1[0] - kink_exact(2.0)).abs() < 1e-13);
        let (st, outs) = run(&mut Kink { ts: vec![], left_closed: false }, [0.0], &[0.0, 2.0], &[], &o);
        assert!((outs[1].1[0] - kink_exact(2.0)).abs() > 1e-13);
        assert!(st.steps + st.rejected > st_bp.steps + st_bp.rejected, "{st:?} vs {st_bp:?}");
    }

    // -------------------------------------------------------------------------- robustness ---

    struct BlowUp;
    impl OdeSystem<1> for BlowUp {
        type Error = ();
        fn rhs(&mut self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
            dy[0] = y[0] * y[0];
            Ok(())
        }
    }

    #[test]
    fn blow_up_reports_collapse() {
        for h_min in [1e-12, 0.0] {
            let o = Dop853Options { h_min, ..Default::default() };
            let r = dop853(&mut BlowUp, [1.0], &[0.0, 2.0], &[], &o, |_, _| Ok(()));
            match r {
                Err(SolveError::StepTooSmall { t, h, .. }) => {
                    // The numerical blow-up time differs from 1 by about the tolerance.
                    assert!(t > 0.99 && t < 1.0 + 1e-6, "t = {t}");
                    assert!(h < 1e-11 || h_min == 0.0);
                }
                Err(SolveError::NonFinite { t }) => assert!(t < 1.0 + 1e-9),
                other => panic!("unexpected result {other:?}"),
            }
        }
    }

    /// Returns NaN for y > 2: steps into that region must be rejected, not accepted.
    struct NanAbove;
    impl OdeSystem<1> for NanAbove {
        type Error = ();
        fn rhs(&mut self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
            dy[0] = if y[0] > 2.0 { f64::NAN } else { 1.0 };
            Ok(())
        }
    }

    #[test]
    fn nan_stage_is_a_rejection() {
        let o = Dop853Options { h_init: 0.5, ..Default::default() };
        let r = dop853(&mut NanAbove, [0.0], &[0.0, 3.0], &[], &o, |_, _| Ok(()));
        // The state reaches 2 at t = 2 and the step size then collapses.
        match r {
            Err(SolveError::StepTooSmall { t, .. }) | Err(SolveError::NonFinite { t }) => {
                assert!((t - 2.0).abs() < 1e-6, "t = {t}")
            }
            other => panic!("unexpected result {other:?}"),
        }
    }

    #[test]
    fn max_steps_is_enforced() {
        let o = Dop853Options { max_steps: 5, h_max: 0.1, ..Default::default() };
        let r = dop853(&mut Decay, [1.0], &[0.0, 10.0], &[], &o, |_, _| Ok(()));
        assert!(matches!(r, Err(SolveError::MaxSteps { max_steps: 5, .. })), "{r:?}");
    }

    struct FailAfter(f64);
    impl OdeSystem<1> for FailAfter {
        type Error = &'static str;
        fn rhs(&mut self, t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), &'static str> {
            if t > self.0 {
                return Err("boom");
            }
            dy[0] = -y[0];
            Ok(())
        }
    }

    #[test]
    fn rhs_and_output_errors_propagate() {
        let o = Dop853Options::default();
        let r = dop853(&mut FailAfter(0.5), [1.0], &[0.0, 1.0], &[], &o, |_, _| Ok(()));
        match r {
            Err(SolveError::Rhs { t, source }) => assert!(t <= 0.5 && source == "boom"),
            other => panic!("unexpected {other:?}"),
        }
        let r =
            dop853(
                &mut FailAfter(9.0),
                [1.0],
                &[0.0, 0.5, 1.0],
                &[],
                &o,
                |t, _| {
                    if t > 0.25 {
                        Err("stop")
                    } else {
                        Ok(())
                    }
                },
            );
        assert_eq!(r, Err(SolveError::Output { t: 0.5, source: "stop" }));
    }

    #[test]
    fn bad_input_is_rejected() {
        let d = Dop853Options::default();
        let bads = [
            Dop853Options { rtol: 0.0, ..d },
            Dop853Options { atol: -1.0, ..d },
            Dop853Options { rtol: f64::NAN, ..d },
            Dop853Options { h_max: 0.0, ..d },
            Dop853Options { h_max: f64::NAN, ..d },
            Dop853Options { h_min: -1.0, ..d },
            Dop853Options { h_init: -0.1, ..d },
            Dop853Options { h_init: 1e-15, ..d },
            Dop853Options { h_min: 1.0, h_max: 0.5, ..d },
        ];
        for o in &bads {
            let r = dop853(&mut Decay, [1.0], &[0.0, 1.0], &[], o, |_, _| Ok(()));
            assert!(matches!(r, Err(SolveError::BadInput { .. })), "{o:?}: {r:?}");
        }
        let cases: [(&[f64], &[f64]); 4] =
            [(&[], &[]), (&[0.0, 1.0, 1.0], &[]), (&[0.0, 1.0], &[0.7, 0.3]), (&[0.0, 1.0], &[f64::NAN])];
        for (times, bps) in cases {
            let r = dop853(&mut Decay, [1.0], times, bps, &d, |_, _| Ok(()));
            assert!(matches!(r, Err(SolveError::BadInput { .. })), "{times:?} {bps:?}: {r:?}");
        }
        let r = dop853(&mut Decay, [f64::NAN], &[0.0, 1.0], &[], &d, |_, _| Ok(()));
        assert!(matches!(r, Err(SolveError::NonFinite { .. })));
        // A single output time: just the initial output, no evaluations.
        let mut n = 0;
        let st = dop853(&mut Decay, [1.0], &[0.0], &[], &d, |_, _| {
            n += 1;
            Ok(())
        })
        .unwrap();
        assert_eq!((n, st), (1, SolveStats::default()));
    }

    // ------------------------------------------------------------------------------- stats ---

    #[test]
    fn evaluation_count_formula() {
        // (a) automatic initial step, output only at the end: 1 + 1 + 12 s + 11 r.
        let mut sys = counting(Decay);
        let (st, _) = run(&mut sys, [1.0], &[0.0, 10.0], &[], &opts(1e-10, 1e-12));
        assert_eq!(st.rhs_evals, 2 + 12 * st.steps + 11 * st.rejected, "{st:?}");
        assert_eq!(st.rhs_evals, sys.ts.len() as u64);

        // (b) a far too large initial step forces rejections: 1 + 12 s + 11 r.
        let mut sys = counting(ExpSin);
        let o = Dop853Options { h_init: 5.0, ..opts(1e-10, 1e-12) };
        let (st, _) = run(&mut sys, [1.0], &[0.0, 10.0], &[], &o);
        assert!(st.rejected > 0, "{st:?}");
        assert_eq!(st.rhs_evals, 1 + 12 * st.steps + 11 * st.rejected, "{st:?}");
        assert_eq!(st.rhs_evals, sys.ts.len() as u64);

        // (c) fine output grid (every step uses the dense output) and two breakpoints:
        //     1 + 1 + 12 s + 11 r + 3 s + 2.
        let mut sys = counting(Harmonic);
        let times = grid(10.0, 1e-4);
        let (st, outs) = run(&mut sys, [1.0, 0.0], &times, &[2.5, 7.5, 11.0], &opts(1e-8, 1e-10));
        assert_eq!(outs.len(), times.len());
        assert_eq!(st.rhs_evals, 2 + 12 * st.steps + 11 * st.rejected + 3 * st.steps + 2, "{st:?}");
        assert_eq!(st.rhs_evals, sys.ts.len() as u64);
        // Steps ended on both breakpoints: closed just below, re-opened just above, never
        // evaluated at the breakpoint itself.
        for b in [2.5f64, 7.5] {
            assert!(!sys.ts.iter().any(|t| t.to_bits() == b.to_bits()));
            assert!(sys.ts.iter().any(|t| t.to_bits() == prev_float(b).to_bits()));
            assert!(sys.ts.iter().any(|t| t.to_bits() == next_float(b).to_bits()));
        }
    }
}
