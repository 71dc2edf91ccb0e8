//! Settings enums name themselves once: [`named_enum!`] gives a fieldless
//! enum its list of variants and names, `Display`, and a `FromStr` whose
//! error lists the valid names (an unknown string is never a fallback).
//! Parameters, flags, metadata and diagnostics all use these names.

use thiserror::Error;

/// A name that is not one of a settings enum's.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[error("{given:?} is not a valid {what}: use one of {}", valid.join(", "))]
pub struct UnknownName {
    /// What was being named.
    pub what: &'static str,
    /// The text given.
    pub given: String,
    /// The valid names.
    pub valid: &'static [&'static str],
}

/// `named_enum!(Type, "what it is", [Type::A => "a", Type::B => "b"])`.
#[macro_export]
macro_rules! named_enum {
    ($t:ty, $what:literal, [$($v:path => $s:literal),+ $(,)?]) => {
        impl $t {
            /// Every variant, in the order of [`Self::NAMES`].
            pub const ALL: &'static [$t] = &[$($v),+];
            /// Every variant's name.
            pub const NAMES: &'static [&'static str] = &[$($s),+];
            /// This variant's name.
            pub fn name(self) -> &'static str {
                match self {
                    $($v => $s),+
                }
            }
        }
        impl ::std::fmt::Display for $t {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }
        impl ::std::str::FromStr for $t {
            type Err = $crate::names::UnknownName;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                match s {
                    $($s => Ok($v),)+
                    _ => Err($crate::names::UnknownName {
                        what: $what,
                        given: s.to_string(),
                        valid: Self::NAMES,
                    }),
                }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Colour {
        Red,
        DarkBlue,
    }
    crate::named_enum!(Colour, "colour", [Colour::Red => "red", Colour::DarkBlue => "dark-blue"]);

    #[test]
    fn names_round_trip_and_unknown_names_are_errors() {
        for c in Colour::ALL {
            assert_eq!(c.to_string().parse::<Colour>(), Ok(*c));
        }
        let e = "blue".parse::<Colour>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "\"blue\" is not a valid colour: use one of red, dark-blue"
        );
        assert!("Red".parse::<Colour>().is_err());
    }
}
