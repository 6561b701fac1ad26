//! "Did you mean `to_throw`?": the known name closest to a misspelled one.
//!
//! Input: the name a file gives and the names it could have meant (states,
//! events, animations, parameters, vars, readers, script functions);
//! output: the closest of them when it is close enough to be a slip of the
//! keyboard, else nothing. Called wherever a loader or a check reports an
//! unknown name.
//!
//! Closeness is the optimal string alignment distance (insertions,
//! deletions, substitutions and swaps of two neighbouring letters, each one
//! step), counted case-insensitively. A name is close when its distance is
//! at most a third of its length (at least one step, at most three): `to_thorw`
//! is one step from `to_throw`, `catsh` one from `catch`.

/// The candidate closest to `name`, if one is close enough; ties go to
/// the candidate given first. A candidate equal to `name` is never offered.
pub fn closest<'a, I, S>(name: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'a S>,
    S: AsRef<str> + ?Sized + 'a,
{
    let wanted: Vec<char> = name.to_lowercase().chars().collect();
    if wanted.is_empty() || wanted.len() > 64 {
        return None;
    }
    let allowed = (wanted.len() / 3).clamp(1, 3);
    let mut best: Option<(usize, String)> = None;
    for c in candidates {
        let c = c.as_ref();
        if c == name {
            continue;
        }
        let other: Vec<char> = c.to_lowercase().chars().collect();
        if other.len().abs_diff(wanted.len()) > allowed || other.len() > 64 {
            continue;
        }
        let dist = distance(&wanted, &other);
        if dist <= allowed && best.as_ref().is_none_or(|(b, _)| dist < *b) {
            best = Some((dist, c.to_string()));
        }
    }
    best.map(|(_, c)| c)
}

/// `": did you mean `X`?"` for the closest candidate, or an empty string:
/// ready to append to a message about the unknown `name`.
pub fn did_you_mean<'a, I, S>(name: &str, candidates: I) -> String
where
    I: IntoIterator<Item = &'a S>,
    S: AsRef<str> + ?Sized + 'a,
{
    match closest(name, candidates) {
        Some(c) => format!("; did you mean `{c}`?"),
        None => String::new(),
    }
}

/// The optimal string alignment distance between `a` and `b`.
fn distance(a: &[char], b: &[char]) -> usize {
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    for i in 0..=a.len() {
        d[i * w] = i;
    }
    for (j, cell) in d.iter_mut().enumerate().take(w) {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[(i - 1) * w + j] + 1)
                .min(d[i * w + j - 1] + 1)
                .min(d[(i - 1) * w + j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[(i - 2) * w + j - 2] + 1);
            }
            d[i * w + j] = v;
        }
    }
    d[a.len() * w + b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: &str, b: &str) -> usize {
        let a: Vec<char> = a.chars().collect();
        let b: Vec<char> = b.chars().collect();
        distance(&a, &b)
    }

    #[test]
    fn distances_count_each_slip_once() {
        assert_eq!(dist("to_thorw", "to_throw"), 1);
        assert_eq!(dist("catsh", "catch"), 1);
        assert_eq!(dist("ball_incomming", "ball_incoming"), 1);
        assert_eq!(dist("", "abc"), 3);
        assert_eq!(dist("abc", "abc"), 0);
        assert_eq!(dist("kitten", "sitting"), 3);
    }

    #[test]
    fn the_closest_name_is_offered_and_far_ones_are_not() {
        let states = ["wait", "catch", "settle", "to_throw", "throw", "back"];
        assert_eq!(closest("to_thorw", &states).as_deref(), Some("to_throw"));
        assert_eq!(closest("Settle", &states).as_deref(), Some("settle"));
        assert_eq!(closest("juggle", &states), None);
        assert_eq!(closest("wait", &states), None, "the name itself");
        assert_eq!(
            did_you_mean("thorw", &states),
            "; did you mean `throw`?".to_string()
        );
        assert_eq!(did_you_mean("xyzzy", &states), String::new());
    }
}
