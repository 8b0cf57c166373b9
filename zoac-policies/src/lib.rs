//! Controllers for zoac.
#![deny(missing_docs)]
