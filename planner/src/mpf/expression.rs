//! Expressions in `d` (metres from the person) and `theta` (radians from the person's front,
//! positive to their left): knowledge-file action models (§4.7.3) and replacement sensing
//! characteristics. Parsed and compiled once by exmex, evaluated per grid cell.
//!
//! exmex's grammar: `+ - * / ^`, parentheses, `sin cos tan asin acos atan exp ln log10 log2
//! sqrt abs signum`, `min(a, b)`, `max(a, b)`, `atan2(y, x)`, constants `PI`, `TAU`, `E`.
//! **Unary operators bind tighter than every binary one**, so `-d^2` is `(-d)^2 = d²`; write
//! `0 - d^2` for −d².

use exmex::prelude::*;

/// Why an expression text was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExpressionError {
    /// The text is not an expression exmex can parse.
    #[error("cannot parse the expression `{text}`: {message}")]
    Parse {
        /// The rejected text.
        text: String,
        /// exmex's explanation.
        message: String,
    },
    /// The expression names a variable other than `d` and `theta`.
    #[error("the expression `{text}` uses the variable `{name}`; only `d` and `theta` exist")]
    UnknownVariable {
        /// The rejected text.
        text: String,
        /// The unknown variable.
        name: String,
    },
}

/// Which value goes into each of the compiled expression's variable slots (exmex orders its
/// variables alphabetically, so a slot is either `d` or `theta`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    Distance,
    Angle,
}

/// A compiled expression in `d` and `theta`.
///
/// ```
/// use planner::mpf::expression::Expression;
/// let model = Expression::parse("0 - exp(0 - (d - 1)^2) * cos(theta / 2)").unwrap();
/// assert!((model.evaluate(1.0, 0.0) + 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Expression {
    text: String,
    compiled: FlatEx<f64>,
    slots: [Slot; 2],
    slot_count: usize,
}

impl Expression {
    /// Parses and compiles `text`; the only variables allowed are `d` and `theta`.
    pub fn parse(text: &str) -> Result<Self, ExpressionError> {
        let compiled = exmex::parse::<f64>(text).map_err(|error| ExpressionError::Parse {
            text: text.to_owned(),
            message: error.msg().to_owned(),
        })?;
        let mut slots = [Slot::Distance; 2];
        let names = compiled.var_names();
        for (slot, name) in slots.iter_mut().zip(names) {
            *slot = match name.as_str() {
                "d" => Slot::Distance,
                "theta" => Slot::Angle,
                _ => {
                    return Err(ExpressionError::UnknownVariable {
                        text: text.to_owned(),
                        name: name.clone(),
                    })
                }
            };
        }
        // Two slots at most: `d` and `theta` are the only names accepted above.
        if let Some(name) = names.get(2) {
            return Err(ExpressionError::UnknownVariable {
                text: text.to_owned(),
                name: name.clone(),
            });
        }
        Ok(Self {
            text: text.to_owned(),
            slot_count: names.len(),
            compiled,
            slots,
        })
    }

    /// The expression's text as given.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The value at distance `d` and angle `theta`; NaN when the expression has no finite value
    /// there (callers decide what NaN means for them).
    pub fn evaluate(&self, d: f64, theta: f64) -> f64 {
        let mut values = [0.0; 2];
        for (value, slot) in values.iter_mut().zip(&self.slots[..self.slot_count]) {
            *value = match slot {
                Slot::Distance => d,
                Slot::Angle => theta,
            };
        }
        match self.compiled.eval(&values[..self.slot_count]) {
            Ok(value) if value.is_finite() => value,
            _ => f64::NAN,
        }
    }
}

impl PartialEq for Expression {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variables_are_bound_by_name_not_position() {
        let expression = Expression::parse("theta * 10 + d").unwrap();
        assert_eq!(expression.evaluate(2.0, 3.0), 32.0);
        let only_theta = Expression::parse("2 * theta").unwrap();
        assert_eq!(only_theta.evaluate(5.0, 0.25), 0.5);
        let constant = Expression::parse("-0.5").unwrap();
        assert_eq!(constant.evaluate(1.0, 1.0), -0.5);
    }

    #[test]
    fn unknown_variable_is_rejected_by_name() {
        let error = Expression::parse("d * x").unwrap_err();
        assert_eq!(
            error,
            ExpressionError::UnknownVariable {
                text: "d * x".into(),
                name: "x".into()
            }
        );
    }

    #[test]
    fn malformed_text_is_a_parse_error() {
        assert!(matches!(
            Expression::parse("d * (1 +"),
            Err(ExpressionError::Parse { .. })
        ));
    }

    #[test]
    fn unary_minus_binds_tighter_than_power() {
        assert_eq!(Expression::parse("-d^2").unwrap().evaluate(3.0, 0.0), 9.0);
        assert_eq!(Expression::parse("0 - d^2").unwrap().evaluate(3.0, 0.0), -9.0);
    }

    #[test]
    fn non_finite_value_is_nan() {
        let expression = Expression::parse("ln(d)").unwrap();
        assert!(expression.evaluate(0.0, 0.0).is_nan());
        assert!(expression.evaluate(-1.0, 0.0).is_nan());
    }
}
