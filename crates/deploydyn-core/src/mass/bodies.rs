//! The carried bodies of a scenario as one list: each entry is a named provider of one kind,
//! dispatched through the [`Body`] enum of [`super::kinds`] (no virtual calls in the integrator's
//! loop), and the list sums their mass properties about C1.

pub use super::kinds::{Body, CustomBody};
use super::law::Law;
use super::{CarriedBody, DeploymentState, MassProps, MassPropsProvider};

/// A body with its scenario name.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedBody {
    /// Unique name (`[A-Za-z0-9_]+`), used in column names and key paths.
    pub name: String,
    /// The provider.
    pub body: Body,
}

impl NamedBody {
    /// The body's output columns: `<name>_progress`, `<name>_<coordinate>` and its extra ones.
    pub fn columns(&self) -> Vec<String> {
        let mut v = vec![format!("{}_progress", self.name)];
        if let Some(c) = self.body.coordinate_name() {
            v.push(format!("{}_{c}", self.name));
        }
        for c in self.body.extra_columns() {
            v.push(format!("{}_{c}", self.name));
        }
        v
    }
}

/// Every carried body of a scenario.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Bodies {
    /// In scenario order (the `[antenna]` shorthand first).
    pub items: Vec<NamedBody>,
    /// Per body, its properties before its motion starts and after it ends (both constant):
    /// a body at rest costs a copy, not an evaluation. Filled by [`Bodies::new`]; empty means
    /// "evaluate always".
    frozen: Vec<Option<Frozen>>,
    /// The start and end times of the bodies that can rest, sorted and distinct.
    events: Vec<f64>,
    /// Per open interval between consecutive events (and before the first, after the last):
    /// the summed properties of the bodies at rest in it and the indices of the moving ones.
    phases: Vec<Phase>,
}

/// The bodies at rest and in motion over one open interval between events.
#[derive(Debug, Clone, PartialEq)]
struct Phase {
    /// Sum of the resting bodies' properties (in index order), if any rests.
    rest: Option<MassProps>,
    /// Indices of the bodies in motion.
    active: Vec<usize>,
}

/// A body's constant properties outside its motion `[t0, t1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frozen {
    t0: f64,
    t1: f64,
    before: MassProps,
    after: MassProps,
}

impl Bodies {
    /// The list, with each body's rest states precomputed. The properties at rest are those
    /// the provider returns at its span's ends, so results are bit-identical to evaluating.
    pub fn new(items: Vec<NamedBody>) -> Self {
        let frozen = items
            .iter()
            .map(|b| {
                // Only the three-phase law returns exact constants (value and zero rates) at and
                // beyond its ends; table and spline laws and table bodies are always evaluated.
                if matches!(b.body, Body::Custom(_)) || !matches!(b.body.law(), Some(Law::Ramp(_))) {
                    return None;
                }
                let (t0, t1) = b.body.motion_span_s();
                if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
                    return None;
                }
                Some(Frozen { t0, t1, before: b.body.mass_props(t0), after: b.body.mass_props(t1) })
            })
            .collect::<Vec<Option<Frozen>>>();
        let mut events: Vec<f64> = frozen.iter().flatten().flat_map(|f| [f.t0, f.t1]).collect();
        events.sort_by(|a, b| a.total_cmp(b));
        events.dedup();
        // Interval k is (events[k-1], events[k]) with events[-1] = -inf, events[n] = +inf.
        let mut phases = Vec::with_capacity(events.len() + 1);
        for k in 0..=events.len() {
            let lo = if k == 0 { f64::NEG_INFINITY } else { events[k - 1] };
            let hi = if k == events.len() { f64::INFINITY } else { events[k] };
            let mut rest: Option<MassProps> = None;
            let mut active = vec![];
            for (i, f) in frozen.iter().enumerate() {
                let resting = match f {
                    Some(f) if hi <= f.t0 => Some(f.before),
                    Some(f) if lo >= f.t1 => Some(f.after),
                    _ => None,
                };
                match resting {
                    Some(p) => rest = Some(rest.map_or(p, |r| r.add(&p))),
                    None => active.push(i),
                }
            }
            phases.push(Phase { rest, active });
        }
        Bodies { items, frozen, events, phases }
    }

    /// Properties of body `i` at `t_s` (a copy when it is at rest).
    #[inline]
    pub fn body_props(&self, i: usize, t_s: f64) -> MassProps {
        match self.frozen.get(i) {
            Some(Some(f)) if t_s <= f.t0 => f.before,
            Some(Some(f)) if t_s >= f.t1 => f.after,
            _ => self.items[i].body.mass_props(t_s),
        }
    }

    /// The body named `name`.
    pub fn get(&self, name: &str) -> Option<&Body> {
        self.items.iter().find(|b| b.name == name).map(|b| &b.body)
    }
    /// Output column names appended by the bodies: `<name>_progress` and `<name>_<coordinate>`.
    pub fn columns(&self) -> Vec<String> {
        self.items.iter().flat_map(NamedBody::columns).collect()
    }
}

impl MassPropsProvider for Bodies {
    /// The sum over the bodies, starting from the first body's own values (so one body's
    /// properties pass through unchanged, bit for bit).
    ///
    /// Several bodies: between the events (a body's start or end) the resting bodies' sum is
    /// precomputed, so only the moving ones are evaluated; exactly at an event every body is
    /// taken in turn.
    #[inline]
    fn mass_props(&self, t_s: f64) -> MassProps {
        let n = self.items.len();
        if n == 0 {
            return MassProps::zero();
        }
        if n > 1 && !self.phases.is_empty() {
            let k = self.events.partition_point(|&e| e < t_s);
            if self.events.get(k) != Some(&t_s) {
                let ph = &self.phases[k];
                // Summed in place (IEEE addition commutes, so b + rest is rest + b bit for bit).
                let mut it = ph.active.iter();
                let mut acc = match it.next() {
                    Some(&i) => {
                        let mut a = self.items[i].body.mass_props(t_s);
                        if let Some(r) = &ph.rest {
                            a.add_assign(r);
                        }
                        a
                    }
                    None => ph.rest.unwrap_or_else(MassProps::zero),
                };
                for &i in it {
                    acc.add_assign(&self.items[i].body.mass_props(t_s));
                }
                return acc;
            }
        }
        let mut acc = self.body_props(0, t_s);
        for i in 1..n {
            acc.add_assign(&self.body_props(i, t_s));
        }
        acc
    }
    fn breakpoints_s(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self.items.iter().flat_map(|b| b.body.breakpoints_s()).collect();
        v.sort_by(|a, b| a.total_cmp(b));
        v.dedup();
        v
    }
    fn is_static(&self) -> bool {
        self.items.iter().all(|b| b.body.is_static())
    }
    fn static_after_s(&self) -> f64 {
        self.items.iter().map(|b| b.body.static_after_s()).fold(f64::NEG_INFINITY, f64::max)
    }
    /// The 0.1 columns come from the body named `antenna` when there is one (a ring), else zeros.
    fn deployment_state(&self, t_s: f64) -> DeploymentState {
        match self.get("antenna") {
            Some(b @ Body::Ring(_)) => b.deployment_state(t_s),
            _ => DeploymentState::default(),
        }
    }
}
