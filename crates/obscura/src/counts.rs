//! Counters: the field-wise sum that every struct of counts (a stage's work, in
//! machine-independent numbers) is added up with across threads, chunks and tiles.

/// `impl AddAssign` for a struct of counters, every field summed: `add_fields!(T { a, b })`.
/// The fields must be all of `T`'s (a destructuring checks it), so a counter added later is
/// summed too or fails to compile.
macro_rules! add_fields {
    ($ty:ident { $($field:ident),+ $(,)? }) => {
        impl std::ops::AddAssign for $ty {
            fn add_assign(&mut self, o: $ty) {
                let $ty { $($field),+ } = o;
                $(self.$field += $field;)+
            }
        }
    };
}
pub(crate) use add_fields;
