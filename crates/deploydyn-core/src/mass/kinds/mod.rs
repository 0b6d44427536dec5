//! The kinds of carried body, one file each, and the one list of them.
//!
//! A kind's file holds everything that makes the kind: its scenario struct (`…Spec`, fields
//! documented with unit and frame), its schema rows (`KEYS`: its own rows and the shared groups
//! it uses), every rule (`build`: checks with the real key path, then the provider), the
//! provider (its mass properties with exact derivatives) and its drawing (`sketch`).
//!
//! The `kinds!` invocation below is the list: one line per kind gives its name (written once), its variant,
//! its module, its spec and its provider. From it come the [`BodySpec`] enum of `[[bodies]]`
//! (tagged by `kind`), the [`Body`] enum of providers (a static `match` in the integrator's loop,
//! no virtual call), the dispatch, [`KIND_NAMES`] and [`KIND_KEYS`].
//!
//! Adding a kind: a file here with its `…Spec`, `KEYS`, `TITLE`, `build`, the provider
//! implementing [`CarriedBody`] (with `sketch`), and one line in `kinds!`.

use super::ctx::Ctx;
use super::law::Law;
use super::sketch::Primitive;
use super::{CarriedBody, DeploymentState, KindName, MassProps, MassPropsProvider};
use crate::error::{fmt_str, CoreError};
use crate::keys::KeyType::*;
use crate::keys::{k, KeyDoc};
use crate::math::Jet;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What a kind's `build` gets besides its spec.
#[derive(Debug, Clone, Copy)]
pub struct BuildCtx<'a> {
    /// The key naming of the body's checks.
    pub ctx: Ctx<'a>,
    /// Directory relative CSV paths resolve against (`None`: the working directory).
    pub base_dir: Option<&'a str>,
    /// The carrier's inertia about C1 (a table body's rows must keep the sum positive definite).
    pub carrier_inertia_kgm2: Matrix3<f64>,
}

/// A user-supplied carried body behind a shared pointer.
#[derive(Clone)]
pub struct CustomBody(pub Arc<dyn CarriedBody>);

impl std::fmt::Debug for CustomBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CustomBody({})", self.0.kind())
    }
}

impl PartialEq for CustomBody {
    fn eq(&self, o: &Self) -> bool {
        Arc::ptr_eq(&self.0, &o.0)
    }
}

/// The keys of every `[[bodies]]` entry (their `kinds` are every kind).
pub const COMMON_KEYS: &[KeyDoc] = &[
    k("bodies.*.name", Name, "", "unique body name, used in column names and key paths").req(),
    k("bodies.*.kind", Enum, "", "kind of carried body").choices(KIND_NAMES).req(),
];

/// The list of kinds. Each line: `Variant("name") => module::Spec -> Provider`; the module
/// (`<module>.rs` beside this file) is declared here too, so a kind is its file and its line.
macro_rules! kinds {
    ($( $(#[$doc:meta])* $variant:ident($name:literal) => $module:ident :: $spec:ident -> $body:ident ),+ $(,)?) => {
        $( pub mod $module; )+

        /// One `[[bodies]]` entry, tagged by `kind`.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "kind")]
        pub enum BodySpec {
            $( $(#[$doc])* #[serde(rename = $name)] $variant($module::$spec), )+
        }

        /// One carried body of any kind. The variants differ in size (a table body is a few
        /// words, a boom several hundred bytes); the list is short and evaluated in the hot
        /// loop, so the values stay inline rather than boxed.
        #[derive(Debug, Clone, PartialEq)]
        #[allow(clippy::large_enum_variant)]
        pub enum Body {
            $( $(#[$doc])* $variant($module::$body), )+
            /// Any other provider (studies, variants, user kinds): one virtual call per evaluation.
            Custom(CustomBody),
        }

        /// The kind names, in the order of the list.
        pub const KIND_NAMES: &[&str] = &[$($name),+];

        /// Each kind's name in titles (`ring` → "ring antenna"), in the order of the list.
        pub const KIND_TITLES: &[(&str, &str)] = &[$(($name, $module::TITLE)),+];

        /// Each kind's schema rows (its groups of [`KeyDoc`]s), in the order of the list.
        pub const KIND_KEYS: &[(&str, &[&[KeyDoc]])] = &[$(($name, $module::KEYS)),+];

        impl BodySpec {
            /// The body's name.
            pub fn name(&self) -> &str {
                match self { $( BodySpec::$variant(s) => &s.name, )+ }
            }
            /// The kind's name.
            pub fn kind(&self) -> &'static str {
                match self { $( BodySpec::$variant(_) => $name, )+ }
            }
            /// The kind's schema rows.
            pub fn keys(&self) -> &'static [&'static [KeyDoc]] {
                match self { $( BodySpec::$variant(_) => $module::KEYS, )+ }
            }
            fn build_body(&self, b: &BuildCtx) -> Result<Body, CoreError> {
                match self { $( BodySpec::$variant(s) => $module::build(s, b).map(Body::$variant), )+ }
            }
        }

        $( impl KindName for $module::$body {
            fn kind(&self) -> &'static str {
                $name
            }
        } )+

        impl KindName for Body {
            fn kind(&self) -> &'static str {
                match self { $( Body::$variant(_) => $name, )+ Body::Custom(c) => c.0.kind() }
            }
        }

        impl Body {
            /// The provider as a trait object (everything but the hot loop's evaluation).
            pub fn as_carried(&self) -> &dyn CarriedBody {
                match self { $( Body::$variant(b) => b, )+ Body::Custom(c) => c.0.as_ref() }
            }
        }

        impl MassPropsProvider for Body {
            #[inline]
            fn mass_props(&self, t_s: f64) -> MassProps {
                match self { $( Body::$variant(b) => b.mass_props(t_s), )+ Body::Custom(c) => c.0.mass_props(t_s) }
            }
            fn breakpoints_s(&self) -> Vec<f64> {
                self.as_carried().breakpoints_s()
            }
            fn is_static(&self) -> bool {
                self.as_carried().is_static()
            }
            fn static_after_s(&self) -> f64 {
                self.as_carried().static_after_s()
            }
            fn deployment_state(&self, t_s: f64) -> DeploymentState {
                self.as_carried().deployment_state(t_s)
            }
        }
    };
}

kinds! {
    /// Ring antenna unwound from a tape drum.
    Ring("ring") => ring::RingSpec -> RingAntenna,
    /// Tape boom from a drum.
    Boom("boom") => boom::BoomSpec -> TapeBoom,
    /// Rigid body turned about a hinge line.
    Hinge("hinge") => hinge::HingeSpec -> Hinge,
    /// Rigid body translated along a line.
    Slide("slide") => slide::SlideSpec -> Slide,
    /// Mass properties from a table.
    Table("table") => table::TableSpec -> TableBody,
}

impl CarriedBody for Body {
    fn law(&self) -> Option<&Law> {
        self.as_carried().law()
    }
    fn progress(&self, t_s: f64) -> f64 {
        self.as_carried().progress(t_s)
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        self.as_carried().coordinate_name()
    }
    fn coordinate(&self, t_s: f64) -> Jet {
        self.as_carried().coordinate(t_s)
    }
    fn motion_span_s(&self) -> (f64, f64) {
        self.as_carried().motion_span_s()
    }
    fn extra_columns(&self) -> &'static [&'static str] {
        self.as_carried().extra_columns()
    }
    fn extra_values(&self, t_s: f64, out: &mut Vec<f64>) {
        self.as_carried().extra_values(t_s, out)
    }
    fn sketch(&self, t_s: f64) -> Vec<Primitive> {
        self.as_carried().sketch(t_s)
    }
}

/// Check that a name is `[A-Za-z0-9_]{1,64}`; `shown` names the key in the message.
pub fn check_name(shown: &str, name: &str) -> Result<(), CoreError> {
    let ok = !name.is_empty() && name.len() <= 64 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(CoreError::config(shown, fmt_str(name), "is not a valid body name", COMMON_KEYS[0].allowed()))
    }
}

impl BodySpec {
    /// Check every rule of the body and build its provider. `ctx` is `None` for a `[[bodies]]`
    /// entry (keys `bodies.<name>.…`) or the shorthand's naming; `base_dir` resolves relative
    /// file paths; the carrier's inertia is needed by the table body's check.
    pub fn build(
        &self,
        ctx: Option<Ctx<'_>>,
        base_dir: Option<&str>,
        carrier_inertia_kgm2: Matrix3<f64>,
    ) -> Result<super::bodies::NamedBody, CoreError> {
        check_name("bodies.name", self.name())?;
        let ctx = ctx.unwrap_or_else(|| Ctx::body(self.name(), self.keys()));
        let body = self.build_body(&BuildCtx { ctx, base_dir, carrier_inertia_kgm2 })?;
        Ok(super::bodies::NamedBody { name: self.name().to_string(), body })
    }
}
