//! What activepose writes, whatever wrote it: files written atomically ([`files`]) and
//! figures in one style ([`plot`]). It sits on nothing of activepose, so that the evaluation
//! (`activepose-eval`) and the trainer (`activepose-train`) are siblings that both use it.

pub mod files;
pub mod plot;
