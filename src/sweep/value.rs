//! Axis values: what an axis writes into a scenario field, and how a random
//! axis draws one.
//!
//! A value is a TOML value as a scenario field takes it: a quantity string
//! with its unit (`"5 mph"`), a bare number, an integer, a string or a
//! boolean. A random axis's bounds are *scalars*: numbers, or quantities
//! whose unit says what they measure; a draw is written in the unit of the
//! first bound (`low`, `mean`), so `low = "-5 mph"`, `high = "2 m/s"` draws
//! in mph.

use crate::units::{read_quantity, si_factor, PhysUnit, UnitError};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

/// Most draws a truncated normal may take for one value: a truncation that
/// keeps the mean keeps at least a small fraction of the mass, and past this
/// many the bounds leave too little to be a sensible sweep.
pub const MAX_REDRAWS: usize = 10_000;

/// The largest |z| [`standard_normal`] returns: √(−2 ln 2⁻⁵³) ≈ 8.57.
const NORMAL_Z_MAX: f64 = 8.6;

/// Problems with one value or pair of bounds (the caller names the field).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ValueError {
    #[error(transparent)]
    Quantity(#[from] UnitError),
    #[error("{0} is not a number or a quantity with its unit")]
    NotScalar(String),
    #[error("{a} and {b} measure different things ({da} and {db})")]
    Dimensions {
        a: String,
        b: String,
        da: String,
        db: String,
    },
    #[error("{0}")]
    Bounds(String),
    #[error("no draw within [{low}, {high}] in {MAX_REDRAWS} tries")]
    Truncation { low: f64, high: f64 },
}

/// A number, with the unit it was written in when it was a quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct Scalar {
    /// The number as written.
    pub value: f64,
    pub unit: Option<PhysUnit>,
    /// The TOML integer it was written as, exactly (`value` rounds those
    /// beyond 2⁵³).
    pub integer: Option<i64>,
}

impl Scalar {
    /// Reads a bound: a TOML number, or a quantity string.
    pub fn from_toml(v: &toml::Value) -> Result<Self, ValueError> {
        match v {
            toml::Value::Integer(i) => Ok(Scalar {
                value: *i as f64,
                unit: None,
                integer: Some(*i),
            }),
            toml::Value::Float(f) if f.is_finite() => Ok(Scalar {
                value: *f,
                unit: None,
                integer: None,
            }),
            toml::Value::String(s) => {
                let (value, unit) = read_quantity(s)?;
                Ok(Scalar {
                    value,
                    unit: Some(unit),
                    integer: None,
                })
            }
            other => Err(ValueError::NotScalar(other.to_string())),
        }
    }

    /// This scalar's number in `other`'s unit; `Err` when they measure
    /// different things.
    pub fn in_unit_of(&self, other: &Scalar) -> Result<f64, ValueError> {
        match (&self.unit, &other.unit) {
            (None, None) => Ok(self.value),
            (Some(a), Some(b)) if a.dimension() == b.dimension() => {
                let v = self.value * si_factor(*a).1 / si_factor(*b).1;
                // A bound near f64's largest, in a smaller unit, overflows.
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(ValueError::Bounds(format!(
                        "{self} is beyond any number in {b}"
                    )))
                }
            }
            (a, b) => Err(ValueError::Dimensions {
                a: self.to_string(),
                b: other.to_string(),
                da: dimension_name(a),
                db: dimension_name(b),
            }),
        }
    }

    /// `value` in this scalar's unit, as a TOML value a scenario reads.
    pub fn with_value(&self, value: f64) -> toml::Value {
        match &self.unit {
            Some(u) => toml::Value::String(format!("{value} {u}")),
            None if self.integer.is_some() => toml::Value::Integer(value as i64),
            None => toml::Value::Float(value),
        }
    }
}

impl std::fmt::Display for Scalar {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.unit, self.integer) {
            (Some(u), _) => write!(f, "\"{} {u}\"", self.value),
            (None, Some(i)) => write!(f, "{i}"),
            (None, None) => write!(f, "{}", self.value),
        }
    }
}

fn dimension_name(u: &Option<PhysUnit>) -> String {
    u.map_or("a bare number".to_string(), |u| u.dimension().to_string())
}

/// A value's position on a plot axis: the number of a scalar in `unit`'s
/// unit (None: not a scalar of that kind, e.g. a file name).
pub fn plot_position(v: &toml::Value, unit: &Scalar) -> Option<f64> {
    Scalar::from_toml(v).ok()?.in_unit_of(unit).ok()
}

/// How a random axis draws.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on `[low, high]`; on the integers `low..=high`, exactly,
    /// when both are integers (`ints`).
    Uniform {
        low: Scalar,
        high_in_low: f64,
        ints: Option<(i64, i64)>,
    },
    /// Normal, redrawn outside `[low, high]` when given.
    Normal {
        mean: Scalar,
        std_in_mean: f64,
        bounds_in_mean: Option<(f64, f64)>,
    },
    /// One of the values, equally likely.
    Choice(Vec<toml::Value>),
}

impl Distribution {
    pub fn uniform(low: Scalar, high: &Scalar) -> Result<Self, ValueError> {
        let high_in_low = high.in_unit_of(&low)?;
        let ints = low.integer.zip(high.integer);
        // Integers compare exactly: beyond 2⁵³ their f64 values may tie.
        let below = match ints {
            Some((lo, hi)) => hi < lo,
            None => high_in_low < low.value,
        };
        if below {
            return Err(ValueError::Bounds(format!(
                "high {high} is below low {low}"
            )));
        }
        // A draw is low + u (high − low): the span must be a number.
        if !(high_in_low - low.value).is_finite() {
            return Err(ValueError::Bounds(format!(
                "the span from low {low} to high {high} is beyond any number"
            )));
        }
        Ok(Distribution::Uniform {
            // Drawn as a number unless both bounds are integers.
            low: Scalar {
                integer: ints.map(|(lo, _)| lo),
                ..low
            },
            high_in_low,
            ints,
        })
    }

    pub fn normal(
        mean: Scalar,
        std: &Scalar,
        bounds: Option<(&Scalar, &Scalar)>,
    ) -> Result<Self, ValueError> {
        let std_in_mean = std.in_unit_of(&mean)?;
        if std_in_mean.is_nan() || std_in_mean <= 0.0 {
            return Err(ValueError::Bounds(format!("std {std} is not positive")));
        }
        // A draw is mean + std z with |z| up to about 9 (Box–Muller on
        // 53-bit uniforms): it must stay a number.
        if !(mean.value.abs() + NORMAL_Z_MAX * std_in_mean).is_finite() {
            return Err(ValueError::Bounds(format!(
                "std {std} about mean {mean} draws beyond any number"
            )));
        }
        let bounds_in_mean = match bounds {
            Some((lo, hi)) => {
                let (lo_v, hi_v) = (lo.in_unit_of(&mean)?, hi.in_unit_of(&mean)?);
                if !(lo_v..=hi_v).contains(&mean.value) {
                    return Err(ValueError::Bounds(format!(
                        "the mean {mean} is not within [low, high] = [{lo}, {hi}]"
                    )));
                }
                Some((lo_v, hi_v))
            }
            None => None,
        };
        Ok(Distribution::Normal {
            mean: Scalar {
                integer: None,
                ..mean
            },
            std_in_mean,
            bounds_in_mean,
        })
    }

    /// One draw.
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> Result<toml::Value, ValueError> {
        match self {
            Distribution::Uniform {
                ints: Some((lo, hi)),
                ..
            } => Ok(toml::Value::Integer(rng.random_range(*lo..=*hi))),
            Distribution::Uniform {
                low, high_in_low, ..
            } => {
                let u: f64 = rng.random();
                Ok(low.with_value(low.value + u * (high_in_low - low.value)))
            }
            Distribution::Normal {
                mean,
                std_in_mean,
                bounds_in_mean,
            } => {
                for _ in 0..MAX_REDRAWS {
                    let v = mean.value + std_in_mean * standard_normal(rng);
                    match bounds_in_mean {
                        Some((lo, hi)) if v < *lo || v > *hi => continue,
                        _ => return Ok(mean.with_value(v)),
                    }
                }
                let (low, high) = bounds_in_mean.unwrap_or((f64::NAN, f64::NAN));
                Err(ValueError::Truncation { low, high })
            }
            Distribution::Choice(values) => Ok(values[rng.random_range(0..values.len())].clone()),
        }
    }

    /// Values that bound every draw, written like a draw (the bounds; each
    /// value of a choice); None for a normal without bounds.
    pub fn extremes(&self) -> Option<Vec<toml::Value>> {
        match self {
            Distribution::Uniform {
                ints: Some((lo, hi)),
                ..
            } => Some(vec![toml::Value::Integer(*lo), toml::Value::Integer(*hi)]),
            Distribution::Uniform {
                low, high_in_low, ..
            } => Some(vec![
                low.with_value(low.value),
                low.with_value(*high_in_low),
            ]),
            Distribution::Normal {
                mean,
                bounds_in_mean,
                ..
            } => bounds_in_mean.map(|(lo, hi)| vec![mean.with_value(lo), mean.with_value(hi)]),
            Distribution::Choice(values) => Some(values.clone()),
        }
    }

    /// The value a draw is written like (for checking the axis's path).
    pub fn example(&self) -> toml::Value {
        match self {
            Distribution::Uniform {
                ints: Some((lo, _)),
                ..
            } => toml::Value::Integer(*lo),
            Distribution::Uniform { low, .. } => low.with_value(low.value),
            Distribution::Normal { mean, .. } => mean.with_value(mean.value),
            Distribution::Choice(values) => values[0].clone(),
        }
    }
}

/// A standard normal variate by Box–Muller (one of the pair; the other is
/// dropped so that every draw takes the same number of words from the
/// stream). `1 − u` keeps the logarithm's argument in (0, 1].
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random();
    let u2: f64 = rng.random();
    (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn s(text: &str) -> Scalar {
        Scalar::from_toml(&toml::Value::String(text.into())).unwrap()
    }

    #[test]
    fn bounds_convert_within_a_dimension_and_refuse_across() {
        // 1 m/s = 1 / 0.44704 mph (international mile).
        let v = s("1 m/s").in_unit_of(&s("0 mph")).unwrap();
        assert!((v - 1.0 / 0.44704).abs() < 1e-12);
        let e = Distribution::uniform(s("-5 mph"), &s("5 deg")).unwrap_err();
        assert!(e.to_string().contains("angle"), "{e}");
        let e = Distribution::uniform(s("5 mph"), &s("-5 mph")).unwrap_err();
        assert!(e.to_string().contains("below"), "{e}");
        assert!(Scalar::from_toml(&toml::Value::String("5 furlong".into())).is_err());
        // Bounds that are numbers as written but not once converted, or
        // whose span or spread is not: refused, not drawn as inf or NaN.
        let e = Distribution::uniform(s("0 mph"), &s("1.7e308 m/s")).unwrap_err();
        assert!(e.to_string().contains("beyond any number in mph"), "{e}");
        let e = Distribution::uniform(s("-1.7e308 m/s"), &s("1.7e308 m/s")).unwrap_err();
        assert!(e.to_string().contains("span"), "{e}");
        let e = Distribution::normal(s("0 m/s"), &s("1e308 m/s"), None).unwrap_err();
        assert!(e.to_string().contains("draws beyond"), "{e}");
        assert!(Distribution::normal(s("0 m/s"), &s("1e300 m/s"), None).is_ok());
        assert!(Scalar::from_toml(&toml::Value::Boolean(true)).is_err());
    }

    #[test]
    fn draws_stay_in_bounds_in_the_low_bounds_unit_and_repeat_per_stream() {
        let d = Distribution::uniform(s("-5 mph"), &s("2 m/s")).unwrap();
        let hi = 2.0 / 0.44704;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..1000 {
            let toml::Value::String(v) = d.draw(&mut rng).unwrap() else {
                panic!("a quantity draws a string")
            };
            let x: f64 = v.strip_suffix(" mph").unwrap().parse().unwrap();
            assert!((-5.0..=hi).contains(&x), "{v}");
        }
        let ints = Distribution::uniform(
            Scalar::from_toml(&toml::Value::Integer(0)).unwrap(),
            &Scalar::from_toml(&toml::Value::Integer(3)).unwrap(),
        )
        .unwrap();
        let mut seen = [false; 4];
        for _ in 0..200 {
            let toml::Value::Integer(i) = ints.draw(&mut rng).unwrap() else {
                panic!("integer bounds draw integers")
            };
            seen[i as usize] = true;
        }
        assert_eq!(seen, [true; 4], "every integer of 0..=3 is drawn");
        // An integer low and a fractional high draw numbers.
        let mixed = Distribution::uniform(
            Scalar::from_toml(&toml::Value::Integer(0)).unwrap(),
            &Scalar::from_toml(&toml::Value::Float(1.5)).unwrap(),
        )
        .unwrap();
        let fractional = (0..50).any(|_| {
            let v = mixed.draw(&mut rng).unwrap().as_float().expect("a float");
            assert!((0.0..=1.5).contains(&v), "{v}");
            v.fract() != 0.0
        });
        assert!(fractional);
        // Integers beyond 2⁵³ are drawn exactly: f64 cannot tell these apart.
        let int = |i: i64| Scalar::from_toml(&toml::Value::Integer(i)).unwrap();
        let big = (1i64 << 60) + 1;
        let wide = Distribution::uniform(int(big), &int(big + 2)).unwrap();
        for _ in 0..50 {
            let toml::Value::Integer(i) = wide.draw(&mut rng).unwrap() else {
                panic!("integer bounds draw integers")
            };
            assert!((big..=big + 2).contains(&i), "{i}");
        }
        let e = Distribution::uniform(int(big), &int(big - 1)).unwrap_err();
        assert!(
            e.to_string()
                .contains("high 1152921504606846976 is below low 1152921504606846977"),
            "{e}"
        );
        let draw = |stream| {
            let mut r = ChaCha8Rng::seed_from_u64(9);
            r.set_stream(stream);
            d.draw(&mut r).unwrap()
        };
        assert_eq!(draw(5), draw(5));
        assert_ne!(draw(5), draw(6));
    }

    #[test]
    fn truncated_normal_has_its_moments_and_bounds() {
        let num = |x: f64| Scalar::from_toml(&toml::Value::Float(x)).unwrap();
        let d = Distribution::normal(num(1.0), &num(0.1), None).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 20_000;
        let xs: Vec<f64> = (0..n)
            .map(|_| d.draw(&mut rng).unwrap().as_float().unwrap())
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // Standard errors at n = 20 000: mean 0.1/√n = 7e-4, std ≈ 0.1/√(2n)
        // = 5e-4; five of them each.
        assert!((mean - 1.0).abs() < 3.5e-3, "{mean}");
        assert!((var.sqrt() - 0.1).abs() < 2.5e-3, "{}", var.sqrt());
        let t = Distribution::normal(num(1.0), &num(0.1), Some((&num(0.95), &num(1.2)))).unwrap();
        for _ in 0..1000 {
            let x = t.draw(&mut rng).unwrap().as_float().unwrap();
            assert!((0.95..=1.2).contains(&x), "{x}");
        }
        assert!(Distribution::normal(num(1.0), &num(0.0), None).is_err());
        assert!(Distribution::normal(num(1.0), &num(0.1), Some((&num(1.1), &num(1.2)))).is_err());
    }
}
