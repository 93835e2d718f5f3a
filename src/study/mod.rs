//! The offline studies on EPN recordings, apart from the live recognizer so that
//! [`crate::hgr`] holds what runs in the console: the cross-session adaptation runs
//! (`eval --adapt`, [`day`]), the on-site split by recording session ([`within`]), the general
//! model and its streaming trainer (`train --general`, `eval --general`, [`general`]) and the
//! onset decider under study ([`onset`]). They use `hgr`; `hgr` never uses them, and the
//! console runs none of them (it loads a general model as a profile file).

pub mod day;
pub mod general;
pub mod onset;
pub mod within;
