//! Typed keyword arguments: each task declares its Gymnasium keyword
//! arguments with their defaults in one struct (`task_args!`); the
//! arguments of an id ([`super::id::parse`]) are checked against it here.
//!
//! The value types ([`ArgValue`]) say which Python literals they take and
//! which they refuse as out of range: floats must be finite (an int is
//! taken as the same float, as Python's arithmetic would), ranges are two
//! numbers with low ≤ high (±inf allowed), `frame_skip` is a positive int.

use std::collections::BTreeMap;
use std::num::NonZeroUsize;

use super::EnvError;
use super::id::Literal;

/// Why a literal does not fit an argument.
#[derive(Debug)]
pub enum Misfit {
    /// Another kind of value (the argument's type is in the error).
    Type,
    /// The right kind, but a value the task cannot take; the reason.
    Range(String),
}

/// A type a keyword argument can have.
pub trait ArgValue: Sized {
    /// The type as Gymnasium's signature writes it, for messages and lists.
    const TYPE: &'static str;
    /// Reads a literal.
    ///
    /// # Errors
    /// [`Misfit::Type`] or [`Misfit::Range`].
    fn from_literal(literal: &Literal) -> Result<Self, Misfit>;
    /// The value as a literal, for canonical ids.
    fn to_literal(&self) -> Literal;
}

impl ArgValue for f64 {
    const TYPE: &'static str = "float";
    fn from_literal(literal: &Literal) -> Result<Self, Misfit> {
        let x = match *literal {
            Literal::Float(x) => x,
            Literal::Int(i) => i as f64,
            _ => return Err(Misfit::Type),
        };
        if x.is_finite() { Ok(x) } else { Err(Misfit::Range("must be finite".into())) }
    }
    fn to_literal(&self) -> Literal {
        Literal::Float(*self)
    }
}

impl ArgValue for bool {
    const TYPE: &'static str = "bool";
    fn from_literal(literal: &Literal) -> Result<Self, Misfit> {
        match *literal {
            Literal::Bool(b) => Ok(b),
            _ => Err(Misfit::Type),
        }
    }
    fn to_literal(&self) -> Literal {
        Literal::Bool(*self)
    }
}

impl ArgValue for NonZeroUsize {
    const TYPE: &'static str = "int";
    fn from_literal(literal: &Literal) -> Result<Self, Misfit> {
        match *literal {
            Literal::Int(i) => {
                usize::try_from(i).ok().and_then(NonZeroUsize::new).ok_or_else(|| Misfit::Range("must be at least 1".into()))
            }
            _ => Err(Misfit::Type),
        }
    }
    fn to_literal(&self) -> Literal {
        Literal::Int(self.get() as i64)
    }
}

impl ArgValue for String {
    const TYPE: &'static str = "str";
    fn from_literal(literal: &Literal) -> Result<Self, Misfit> {
        match literal {
            Literal::Str(s) if s.is_empty() => Err(Misfit::Range("must not be empty".into())),
            Literal::Str(s) => Ok(s.clone()),
            _ => Err(Misfit::Type),
        }
    }
    fn to_literal(&self) -> Literal {
        Literal::Str(self.clone())
    }
}

/// An interval `(low, high)` of a health check or a clip: two numbers,
/// either may be infinite, low ≤ high.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

/// `Range { low, high }`.
pub const fn range(low: f64, high: f64) -> Range {
    Range { low, high }
}

impl ArgValue for Range {
    const TYPE: &'static str = "tuple[float, float]";
    fn from_literal(literal: &Literal) -> Result<Self, Misfit> {
        let Literal::Tuple(items) = literal else { return Err(Misfit::Type) };
        let number = |l: &Literal| match *l {
            Literal::Float(x) => Some(x),
            Literal::Int(i) => Some(i as f64),
            _ => None,
        };
        let [Some(low), Some(high)] = [items.first().and_then(number), items.get(1).and_then(number)] else {
            return Err(Misfit::Type);
        };
        if items.len() != 2 {
            return Err(Misfit::Type);
        }
        if low.is_nan() || high.is_nan() {
            return Err(Misfit::Range("must not be nan".into()));
        }
        if low > high {
            return Err(Misfit::Range("low end above high end".into()));
        }
        Ok(Range { low, high })
    }
    fn to_literal(&self) -> Literal {
        Literal::Tuple(vec![Literal::Float(self.low), Literal::Float(self.high)])
    }
}

/// A body named by its index or its name (Ant's `main_body`).
#[derive(Debug, Clone, PartialEq)]
pub enum BodyRef {
    /// `model.body(i)`.
    Index(usize),
    /// `model.body("name")`.
    Name(String),
}

impl ArgValue for BodyRef {
    const TYPE: &'static str = "int | str";
    fn from_literal(literal: &Literal) -> Result<Self, Misfit> {
        match literal {
            Literal::Int(i) => usize::try_from(*i).map(BodyRef::Index).map_err(|_| Misfit::Range("must not be negative".into())),
            Literal::Str(_) => String::from_literal(literal).map(BodyRef::Name),
            _ => Err(Misfit::Type),
        }
    }
    fn to_literal(&self) -> Literal {
        match self {
            BodyRef::Index(i) => Literal::Int(*i as i64),
            BodyRef::Name(s) => Literal::Str(s.clone()),
        }
    }
}

/// One keyword argument, for listings.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ArgInfo {
    /// Gymnasium's name.
    pub name: &'static str,
    /// Its type, as Gymnasium's signature writes it.
    pub ty: &'static str,
    /// The default as Python's `repr` writes it.
    pub default: String,
    /// What it does.
    pub doc: &'static str,
}

/// A task's keyword arguments: built by `task_args!`.
pub trait TaskArgs: Default + Sized {
    /// The argument names, in declaration order.
    const KEYS: &'static [&'static str];
    /// Reads the arguments of an id over the defaults.
    ///
    /// # Errors
    /// The errors of [`convert`] and [`unknown`].
    fn from_kwargs(task: &str, kwargs: &BTreeMap<String, Literal>) -> Result<Self, EnvError>;
    /// Every argument with its value.
    fn to_kwargs(&self) -> Vec<(&'static str, Literal)>;
    /// Every argument with its type, default and doc.
    fn describe() -> Vec<ArgInfo>;

    /// The arguments that differ from the defaults (by their `repr`), in
    /// key order: what a canonical id writes.
    fn non_default(&self) -> Vec<(&'static str, Literal)> {
        let defaults = Self::default().to_kwargs();
        let mut out: Vec<_> =
            self.to_kwargs().into_iter().zip(defaults).filter(|((_, v), (_, d))| v.repr() != d.repr()).map(|(kv, _)| kv).collect();
        out.sort_by_key(|(k, _)| *k);
        out
    }
}

/// Reads argument `key` of `task`.
///
/// # Errors
/// [`EnvError::ArgumentType`] or [`EnvError::ArgumentRange`].
pub fn convert<T: ArgValue>(task: &str, key: &str, literal: &Literal) -> Result<T, EnvError> {
    T::from_literal(literal).map_err(|misfit| match misfit {
        Misfit::Type => EnvError::ArgumentType { task: task.to_owned(), key: key.to_owned(), expected: T::TYPE, got: literal.describe() },
        Misfit::Range(reason) => EnvError::ArgumentRange { task: task.to_owned(), key: key.to_owned(), value: literal.repr(), reason },
    })
}

/// Keyword arguments of Gymnasium's `MujocoEnv` that only change how an
/// environment is drawn; mgail does not render, so it refuses them rather
/// than accept and ignore them.
const RENDERING: &[&str] =
    &["default_camera_config", "render_mode", "width", "height", "camera_id", "camera_name", "visual_options", "max_geom"];

/// The error for a key `task` does not take.
pub fn unknown(task: &str, key: &str, known: &'static [&'static str]) -> EnvError {
    if RENDERING.contains(&key) {
        return EnvError::UnsupportedArgument {
            task: task.to_owned(),
            key: key.to_owned(),
            reason: "it only affects rendering, which mgail does not do",
        };
    }
    EnvError::UnknownArgument { task: task.to_owned(), key: key.to_owned(), known: known.to_vec() }
}

/// Declares a task's argument struct: fields with their types and
/// Gymnasium's defaults, and the [`TaskArgs`] implementation that reads,
/// writes and lists them.
macro_rules! task_args {
    ($(#[$meta:meta])* pub struct $name:ident { $( $(#[doc = $doc:literal])* $field:ident : $ty:ty = $default:expr ),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name { $( $(#[doc = $doc])* pub $field: $ty, )* }

        impl Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        impl $crate::env::args::TaskArgs for $name {
            const KEYS: &'static [&'static str] = &[$(stringify!($field)),*];

            fn from_kwargs(task: &str, kwargs: &std::collections::BTreeMap<String, $crate::env::id::Literal>) -> Result<Self, $crate::env::EnvError> {
                let mut args = Self::default();
                for (key, value) in kwargs {
                    match key.as_str() {
                        $( stringify!($field) => args.$field = $crate::env::args::convert(task, key, value)?, )*
                        _ => return Err($crate::env::args::unknown(task, key, Self::KEYS)),
                    }
                }
                Ok(args)
            }

            fn to_kwargs(&self) -> Vec<(&'static str, $crate::env::id::Literal)> {
                vec![$( (stringify!($field), $crate::env::args::ArgValue::to_literal(&self.$field)) ),*]
            }

            fn describe() -> Vec<$crate::env::args::ArgInfo> {
                let defaults = Self::default();
                vec![$( $crate::env::args::ArgInfo {
                    name: stringify!($field),
                    ty: <$ty as $crate::env::args::ArgValue>::TYPE,
                    default: $crate::env::args::ArgValue::to_literal(&defaults.$field).repr(),
                    doc: concat!($($doc),*).trim_ascii(),
                } ),*]
            }
        }
    };
}
pub(crate) use task_args;

/// What every MuJoCo task's arguments hold: the model file and the
/// physics steps per environment step (Gymnasium's `MujocoEnv` arguments).
pub trait MujocoArgs {
    /// `xml_file`: a Gymnasium asset name, or a path.
    fn xml_file(&self) -> &str;
    /// `frame_skip`.
    fn frame_skip(&self) -> usize;
}

/// [`task_args!`] for a MuJoCo task: the struct starts with `xml_file` and
/// `frame_skip` (with the defaults given in the parentheses), followed by
/// the task's own arguments, and implements [`MujocoArgs`].
macro_rules! mujoco_task_args {
    ($(#[$meta:meta])* pub struct $name:ident (xml_file = $xml:literal, frame_skip = $skip:literal) { $($fields:tt)* }) => {
        $crate::env::args::task_args! {
            $(#[$meta])*
            pub struct $name {
                /// The MJCF model: a Gymnasium asset name, or a path (`./`, `/`, `~`).
                xml_file: String = $xml.into(),
                /// Physics steps per environment step.
                frame_skip: ::std::num::NonZeroUsize = $crate::env::args::skip($skip),
                $($fields)*
            }
        }

        impl $crate::env::args::MujocoArgs for $name {
            fn xml_file(&self) -> &str {
                &self.xml_file
            }
            fn frame_skip(&self) -> usize {
                self.frame_skip.get()
            }
        }
    };
}
pub(crate) use mujoco_task_args;

/// `frame_skip` as a literal default.
pub const fn skip(n: usize) -> NonZeroUsize {
    match NonZeroUsize::new(n) {
        Some(n) => n,
        None => panic!("frame_skip must be at least 1"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::id::parse;

    task_args! {
        /// A test task's arguments.
        pub struct DemoArgs {
            /// A weight.
            weight: f64 = 1e-3,
            /// A flag.
            flag: bool = true,
            /// A range.
            band: Range = range(0.7, f64::INFINITY),
            /// Steps.
            frame_skip: NonZeroUsize = skip(4),
            /// A body.
            main_body: BodyRef = BodyRef::Index(1),
        }
    }

    fn read(id: &str) -> Result<DemoArgs, EnvError> {
        let p = parse(id).unwrap();
        DemoArgs::from_kwargs(&p.task, &p.args)
    }

    #[test]
    fn arguments_override_the_defaults() {
        let a = read("Demo-v0:weight=2,band=(0.5,3.0),frame_skip=2,main_body=torso").unwrap();
        assert_eq!(a.weight, 2.0);
        assert_eq!(a.band, range(0.5, 3.0));
        assert_eq!(a.frame_skip.get(), 2);
        assert_eq!(a.main_body, BodyRef::Name("torso".into()));
        assert!(a.flag);
        let keys: Vec<&str> = a.non_default().iter().map(|(k, _)| *k).collect();
        assert_eq!(keys, ["band", "frame_skip", "main_body", "weight"]);
        assert!(read("Demo-v0:weight=0.001,band=(0.7,inf),flag=True").unwrap().non_default().is_empty());
        let info = DemoArgs::describe();
        assert_eq!((info[0].name, info[0].ty, info[0].default.as_str(), info[0].doc), ("weight", "float", "0.001", "A weight."));
        assert_eq!(info[2].default, "(0.7,inf)");
    }

    #[test]
    fn errors_name_the_key_and_the_problem() {
        let cases = [
            ("Demo-v0:wieght=1.0", "wieght", "weight, flag, band"),
            ("Demo-v0:weight=True", "weight", "expected float, got bool True"),
            ("Demo-v0:flag=1", "flag", "expected bool, got int 1"),
            ("Demo-v0:weight=inf", "weight", "must be finite"),
            ("Demo-v0:band=(3.0,0.5)", "band", "low end above high end"),
            ("Demo-v0:band=(1.0,2.0,3.0)", "band", "expected tuple[float, float]"),
            ("Demo-v0:frame_skip=0", "frame_skip", "at least 1"),
            ("Demo-v0:frame_skip=2.0", "frame_skip", "expected int, got float 2.0"),
            ("Demo-v0:main_body=-1", "main_body", "negative"),
            ("Demo-v0:render_mode=human", "render_mode", "rendering"),
        ];
        for (id, key, needle) in cases {
            let err = read(id).unwrap_err().to_string();
            assert!(err.contains(key) && err.contains(needle) && err.contains("Demo-v0"), "{id}: {err}");
        }
    }
}
