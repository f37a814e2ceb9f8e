//! Small text helpers the subcommands share: counted nouns, budgets and figures as the
//! messages and pages print them.

use weld::render::Budget;

/// `n` and the noun, singular for one ("1 iteration", "2 iterations").
pub fn count(n: u64, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// `x` with two decimals, or in scientific notation where that would print more than a
/// dozen digits (a figure of a summary line stays short, whatever the image).
pub fn bounded(x: f64) -> String {
    if x.is_finite() && x.abs() < 1e9 {
        format!("{x:.2}")
    } else {
        format!("{x:.2e}")
    }
}

/// The budget a job runs for (for reports and benches that reuse the render options).
pub fn describe_budget(b: Budget) -> String {
    match b {
        Budget::Iterations(n) => count(n, "iteration"),
        Budget::Time(t) => format!("{t} s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_budgets() {
        assert_eq!(count(1, "iteration"), "1 iteration");
        assert_eq!(count(0, "image"), "0 images");
        assert_eq!(describe_budget(Budget::Iterations(3)), "3 iterations");
        assert_eq!(describe_budget(Budget::Time(2.5)), "2.5 s");
        assert_eq!(bounded(12.345), "12.35");
        assert_eq!(bounded(3.4e40), "3.40e40");
    }
}
