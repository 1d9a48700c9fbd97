//! The failure report of a run: failed scenarios grouped by the kind of
//! their message, with the range of every number in it, so that a million
//! failures print as a few lines (`run`'s summary, `status`, the report).

use std::collections::BTreeMap;

/// Failed scenarios grouped by kind: the message with its numbers masked
/// ("body pitch −102.8°" and "−114.2°" are one kind), each kind with its
/// count and the range of every masked number. Bounded by the number of
/// kinds, not of messages.
#[derive(Debug, Clone, Default)]
pub struct Failures {
    kinds: BTreeMap<String, FailureKind>,
}

/// One kind of failure: how many, the text around its numbers, and each
/// number's least and largest value (with their text as printed).
#[derive(Debug, Clone)]
struct FailureKind {
    count: u64,
    text: Vec<String>,
    ranges: Vec<((f64, String), (f64, String))>,
}

/// Splits `msg` at its numbers: the text between them (one more than the
/// numbers) and the numbers with their text. A number starts at a digit, or
/// a sign (`-`, `+`, `−`) before one, not inside a word or a dotted key
/// (`axle 2` is masked, `vehicle.axles.2.load`, `f1` and `0b101` are not),
/// with an optional fraction and exponent.
fn split_numbers(msg: &str) -> (Vec<String>, Vec<(f64, String)>) {
    let c: Vec<char> = msg.chars().collect();
    let word = |ch: char| ch.is_alphanumeric() || ch == '_';
    let (mut text, mut nums) = (vec![String::new()], Vec::new());
    let mut i = 0;
    while i < c.len() {
        let starts = |j: usize| c.get(j).is_some_and(|d| d.is_ascii_digit());
        let prev_ok = i == 0 || !(word(c[i - 1]) || c[i - 1] == '.');
        let sign = matches!(c[i], '-' | '+' | '−') && starts(i + 1);
        if prev_ok && (starts(i) || sign) {
            let mut j = i + usize::from(sign);
            while starts(j) {
                j += 1;
            }
            if c.get(j) == Some(&'.') && starts(j + 1) {
                j += 1;
                while starts(j) {
                    j += 1;
                }
            }
            if matches!(c.get(j), Some('e' | 'E')) {
                let k = j + 1 + usize::from(matches!(c.get(j + 1), Some('-' | '+')));
                if starts(k) {
                    j = k;
                    while starts(j) {
                        j += 1;
                    }
                }
            }
            if !c.get(j).is_some_and(|&d| word(d)) {
                let s: String = c[i..j].iter().collect();
                if let Ok(v) = s.replace('−', "-").parse::<f64>() {
                    nums.push((v, s));
                    text.push(String::new());
                    i = j;
                    continue;
                }
            }
            // Part of a word (`2nd`, `0b101`): copied as it is.
            let mut k = j;
            while c.get(k).is_some_and(|&d| word(d)) {
                k += 1;
            }
            text.last_mut().expect("never empty").extend(&c[i..k]);
            i = k;
            continue;
        }
        text.last_mut().expect("never empty").push(c[i]);
        i += 1;
    }
    (text, nums)
}

impl Failures {
    /// Counts one failed scenario with status `msg`.
    pub fn add(&mut self, msg: &str) {
        let (text, nums) = split_numbers(msg);
        let key = text.join("#");
        let k = self.kinds.entry(key).or_insert_with(|| FailureKind {
            count: 0,
            text,
            ranges: nums.iter().map(|n| (n.clone(), n.clone())).collect(),
        });
        k.count += 1;
        for (r, n) in k.ranges.iter_mut().zip(nums) {
            if n.0 < r.0 .0 {
                r.0 = n.clone();
            }
            if n.0 > r.1 .0 {
                r.1 = n;
            }
        }
    }

    /// Failed scenarios in all.
    pub fn total(&self) -> u64 {
        self.kinds.values().map(|k| k.count).sum()
    }

    /// Number of kinds.
    pub fn kinds(&self) -> usize {
        self.kinds.len()
    }

    /// The `shown` most frequent kinds, largest count first, each as
    /// (count, the message with every varying number as its range
    /// `[least … largest]`), and the kinds and scenarios left out.
    pub fn summary(&self, shown: usize) -> (Vec<(u64, String)>, usize, u64) {
        let mut all: Vec<(&String, &FailureKind)> = self.kinds.iter().collect();
        all.sort_by(|a, b| b.1.count.cmp(&a.1.count).then(a.0.cmp(b.0)));
        let lines = all
            .iter()
            .take(shown)
            .map(|(_, k)| {
                let mut out = k.text[0].clone();
                for (r, t) in k.ranges.iter().zip(&k.text[1..]) {
                    if r.0 .1 == r.1 .1 {
                        out.push_str(&r.0 .1);
                    } else {
                        out.push_str(&format!("[{} … {}]", r.0 .1, r.1 .1));
                    }
                    out.push_str(t);
                }
                (k.count, out)
            })
            .collect();
        let rest = &all[all.len().min(shown)..];
        (lines, rest.len(), rest.iter().map(|(_, k)| k.count).sum())
    }
}
