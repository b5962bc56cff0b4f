//! Robustness: thousands of mutated paper models (lines deleted, duplicated or swapped,
//! characters changed) never panic the loader, and every rejection is well formed: at least
//! one diagnostic, each with a location inside the file and a message.

use easc_model::load_str;

const IDEAL: &str = include_str!("../../../examples/paper-ideal.yaml");
const WALL: &str = include_str!("../../../examples/planar-2dof-wall.yaml");

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn mutate(src: &str, rng: &mut Lcg) -> String {
    let mut lines: Vec<String> = src.lines().map(str::to_string).collect();
    for _ in 0..1 + rng.below(3) {
        let n = lines.len();
        let i = rng.below(n);
        match rng.below(6) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => lines.swap(i, rng.below(n)),
            _ => {
                let chars: Vec<char> = lines[i].chars().collect();
                if chars.is_empty() {
                    continue;
                }
                let k = rng.below(chars.len());
                let repl = [
                    ' ', ':', '-', '{', '}', '[', ']', '0', '.', 'x', '/', '*', '#', '\t',
                ];
                let mut c = chars.clone();
                c[k] = repl[rng.below(repl.len())];
                lines[i] = c.into_iter().collect();
            }
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn mutated_models_never_panic_and_errors_are_located() {
    let mut rng = Lcg(0x5eed);
    let (mut rejected, mut accepted) = (0, 0);
    for base in [IDEAL, WALL] {
        for _ in 0..1500 {
            let src = mutate(base, &mut rng);
            let lines = src.lines().count() as u32 + 1;
            match load_str(&src, "m.yaml") {
                Ok(_) => accepted += 1,
                Err(d) => {
                    rejected += 1;
                    assert!(!d.is_empty(), "rejected without a diagnostic:\n{src}");
                    for e in d.errors() {
                        assert!(
                            e.span.line >= 1 && e.span.line <= lines && e.span.col >= 1,
                            "bad location {:?} in\n{src}\n{d}",
                            e.span
                        );
                        assert!(!e.message.is_empty());
                    }
                }
            }
        }
    }
    // most mutations break something; some (comments, blank lines) do not
    assert!(rejected > 2000, "{rejected} rejected, {accepted} accepted");
    assert!(accepted > 0);
}
