//! Tasks for zoac.
#![deny(missing_docs)]
