//! The contact configuration of the tires, a ground-floor type: the model
//! builds and the solver walks configurations, and [`crate::error`] names
//! the one an eigendecomposition failed on, so it lives below all three.

/// A contact configuration: bit k set while tire k is on the deck (or on
/// rigid ground). 64 bits: a 3-D truck of 16 axles has 32 tires.
pub type ContactSet = u64;
