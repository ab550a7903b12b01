//! Value lists as people type them: `start:stop:step` (inclusive) or `a,b,c`.

/// Rounds to 1e-12 (away the last-bit noise of `start + i·step`, so `0.05·3` prints as `0.15`).
pub fn tidy(x: f64) -> f64 {
    let r = (x * 1e12).round() / 1e12;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// Expands `start:stop:step` (inclusive of `stop` when it lies on the grid) or `a,b,c`.
pub fn parse_list(text: &str) -> Result<Vec<f64>, String> {
    let text = text.trim();
    let num = |s: &str| -> Result<f64, String> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("'{}' is not a finite number", s.trim()))
    };
    if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() != 3 {
            return Err(format!("'{text}' is not start:stop:step"));
        }
        let (a, b, h) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        range(a, b, h)
    } else {
        let v: Vec<f64> = text.split(',').map(num).collect::<Result<_, _>>()?;
        if v.is_empty() {
            return Err("empty list".into());
        }
        Ok(v)
    }
}

/// `start, start+step, …` up to `stop` inclusive (within 1e-9 of a step).
pub fn range(start: f64, stop: f64, step: f64) -> Result<Vec<f64>, String> {
    if step.is_nan() || step <= 0.0 {
        return Err(format!("step {step} must be positive"));
    }
    if stop < start {
        return Err(format!("stop {stop} is below start {start}"));
    }
    let n = ((stop - start) / step + 1e-9).floor() as usize + 1;
    if n > 10_000_000 {
        return Err(format!(
            "{n} values: step {step} is too small for {start}:{stop}"
        ));
    }
    Ok((0..n).map(|i| tidy(start + step * i as f64)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_inclusive_and_tidy() {
        assert_eq!(
            parse_list("0:0.2:0.05").unwrap(),
            vec![0.0, 0.05, 0.1, 0.15, 0.2]
        );
        assert_eq!(parse_list("1,2.5,3").unwrap(), vec![1.0, 2.5, 3.0]);
        assert_eq!(parse_list("0.05:2.0:0.05").unwrap().len(), 40);
    }

    #[test]
    fn bad_lists_are_refused() {
        assert!(parse_list("0:1:0").unwrap_err().contains("step"));
        assert!(parse_list("0:1:-0.1").is_err());
        assert!(parse_list("1:0:0.1").is_err());
        assert!(parse_list("0:1").is_err());
        assert!(parse_list("a,b").is_err());
        assert!(parse_list("1,nan").is_err());
    }
}
