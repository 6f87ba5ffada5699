//! `--chaos-every N`: after recording a multiple of N (not the last step), with no recovery
//! under way, one child is SIGKILLed, chosen by an LCG of the chaos seed.

pub struct Chaos {
    every: u32,
    steps: u32,
    state: u64,
}

impl Chaos {
    pub fn new(every: u32, seed: u64, steps: u32) -> Chaos {
        Chaos { every, steps, state: seed ^ 0x9e37_79b9_7f4a_7c15 }
    }

    /// Step `recorded` is recorded, `calm` (nothing being replaced): the place, among
    /// `children`, of the one to kill, if any.
    pub fn victim(&mut self, recorded: u32, calm: bool, children: usize) -> Option<usize> {
        if self.every == 0 || !recorded.is_multiple_of(self.every) || recorded >= self.steps || !calm {
            return None;
        }
        self.state = self.state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        Some(((self.state >> 33) as usize) % children.max(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chaos_strikes_every_n_recorded_steps_when_calm_never_at_the_last_and_as_its_seed_says() {
        let mut c = Chaos::new(5, 1, 20);
        let picks: Vec<Option<usize>> = (1..=20).map(|s| c.victim(s, true, 10)).collect();
        let at: Vec<u32> = (1..=20).filter(|s| picks[*s as usize - 1].is_some()).collect();
        assert_eq!(at, vec![5, 10, 15], "every 5 steps, and not at the last");
        assert!(picks.iter().flatten().all(|&i| i < 10));
        let mut again = Chaos::new(5, 1, 20);
        let replay: Vec<Option<usize>> = (1..=20).map(|s| again.victim(s, true, 10)).collect();
        assert_eq!(picks, replay, "the same seed picks the same victims");
        let mut calm_later = Chaos::new(5, 1, 20);
        assert_eq!(calm_later.victim(5, false, 10), None, "no kill while an agent is replaced");
        assert_eq!(calm_later.victim(10, true, 10), picks[4], "a skipped kill does not use up the seed");
        assert_eq!(Chaos::new(0, 1, 20).victim(5, true, 10), None, "0: never");
    }
}
