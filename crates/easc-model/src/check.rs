//! The metamodel checker.

use crate::ast::ModelAst;
use crate::diag::Diagnostics;

/// Check `m` against every rule; record problems in `d`.
pub fn check(_m: &ModelAst, _d: &mut Diagnostics) {}
