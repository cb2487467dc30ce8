//! Values beside their names, for checks whose errors name the field at fault.

/// `[("a", owner.a), ("b", owner.b), ...]`: each field's value beside its name, so a check
/// over a list of fields names the one at fault without writing each name twice.
/// `named_fields!(owner => "prefix."; a, b)` prefixes the names (a nested table's fields:
/// `[("prefix.a", owner.a), ("prefix.b", owner.b)]`). The fields must share one type.
///
/// ```
/// struct Speeds { walk: f32, run: f32 }
/// let speeds = Speeds { walk: 1.4, run: -3.0 };
/// let bad = activepose_geometry::named_fields!(speeds; walk, run)
///     .into_iter()
///     .find(|(_, v)| *v <= 0.0);
/// assert_eq!(bad, Some(("run", -3.0)));
/// let nested = activepose_geometry::named_fields!(speeds => "speeds."; walk);
/// assert_eq!(nested, [("speeds.walk", 1.4)]);
/// ```
#[macro_export]
macro_rules! named_fields {
    ($owner:expr => $prefix:literal; $($field:ident),+ $(,)?) => {
        [$((concat!($prefix, stringify!($field)), $owner.$field)),+]
    };
    ($owner:expr; $($field:ident),+ $(,)?) => {
        [$((stringify!($field), $owner.$field)),+]
    };
}
