//! How far a place agent has published, as one ordered number, and the rule that decides
//! whether a notification would find a neighbour's input complete.
//!
//! A tile waits, once a step, for every neighbour's exchange (`Step(t)`; after a roll-back
//! also `Halo(s)`). If each neighbour woke it as it published, the tile would wake up to
//! eight times for one exchange, seven of them for nothing. Instead every place agent writes its
//! progress to its board after publishing, then (after a full fence) reads what the tiles
//! around it have published, and wakes neighbour `n` only if `n` and all of `n`'s other
//! neighbours have published the exchange too ([`completes`]). For its own neighbours it
//! reads their exchange ports (each sends its exchange before it writes its progress, so
//! the port shows at least what the board would); only the tiles two away that are not
//! neighbours are read from their boards.
//!
//! Why no wake-up is lost: each publisher does *publish; write own progress; fence; read
//! others*, and the waiting tile does *write own progress; fence; read its inputs* before it
//! sleeps. The fences are totally ordered; whoever fences last among a tile and its
//! neighbours sees everyone else's writes: if that is the tile, it finds its input complete
//! and does not sleep; otherwise that neighbour sees the rule hold and notifies it. Two
//! that fence at nearly the same moment may both notify (a spare wake-up, never a missed
//! one). The interval tick of every agent remains the safety net.

pub use crate::wire::Exchange;

/// `(epoch, step, exchange)` as one number that grows with each: a tile of a later epoch
/// is ahead of every tile of an earlier one, and within an epoch `Halo(s)` (its first
/// exchange after a roll-back to `s`) comes before `Step(s + 1)`.
pub fn progress(epoch: u32, step: u32, ex: Exchange) -> u64 {
    let within = match ex {
        Exchange::Halo => (step as u64) * 2,
        Exchange::Step => (step as u64 * 2).saturating_sub(1),
    };
    ((epoch as u64) << 32) | within.min(u32::MAX as u64)
}

/// Whether waking the neighbour whose progress is `neighbour` completes its wait for the
/// exchange `mine` just published: it has published that exchange itself, and so has each
/// of its other neighbours (`others`).
pub fn completes(mine: u64, neighbour: u64, others: impl IntoIterator<Item = u64>) -> bool {
    neighbour >= mine && others.into_iter().all(|o| o >= mine)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_orders_epoch_then_step_then_exchange() {
        let p = |e, t, x| progress(e, t, x);
        assert!(p(0, 1, Exchange::Step) < p(0, 2, Exchange::Step));
        assert!(p(0, 4, Exchange::Halo) < p(0, 5, Exchange::Step));
        assert!(p(0, 4, Exchange::Step) < p(0, 4, Exchange::Halo));
        assert!(p(0, 9_999, Exchange::Step) < p(1, 0, Exchange::Halo));
        assert_eq!(p(0, 0, Exchange::Halo), 0);
        assert_eq!(p(0, 1, Exchange::Step), 1);
    }

    #[test]
    fn only_the_last_publisher_wakes() {
        let me = progress(0, 5, Exchange::Step);
        let behind = progress(0, 4, Exchange::Step);
        // the neighbour has not published this exchange: it is not waiting for it yet
        assert!(!completes(me, behind, [me, me]));
        // one of its other neighbours has not published: that one will wake it
        assert!(!completes(me, me, [me, behind]));
        // everyone has: wake it
        assert!(completes(me, me, [me, progress(0, 6, Exchange::Step)]));
        // a neighbour still in an older epoch is behind, whatever its step
        assert!(!completes(progress(1, 2, Exchange::Halo), progress(0, 9, Exchange::Step), []));
    }

    /// Every interleaving of two neighbours publishing to a third, each doing "write own
    /// progress, then read the others": whoever reads last sees the others, so at least
    /// one notification (or the waiter's own check) finds the input complete.
    #[test]
    fn some_publisher_always_sees_the_input_complete() {
        // three actors: the waiter W and two publishers A, B; each does write then read.
        // A schedule is the order of their 6 operations with each write before its read.
        let ops = ["Ww", "Wr", "Aw", "Ar", "Bw", "Br"];
        let mut found = 0;
        let mut perm: Vec<usize> = (0..6).collect();
        loop {
            let pos = |op: &str| perm.iter().position(|&i| ops[i] == op).unwrap();
            let valid = ["W", "A", "B"].iter().all(|a| pos(&format!("{a}w")) < pos(&format!("{a}r")));
            if valid {
                found += 1;
                let sees = |reader: &str, writer: &str| pos(&format!("{writer}w")) < pos(&format!("{reader}r"));
                let waiter_done = sees("W", "A") && sees("W", "B");
                let a_wakes = sees("A", "W") && sees("A", "B");
                let b_wakes = sees("B", "W") && sees("B", "A");
                assert!(waiter_done || a_wakes || b_wakes, "schedule {perm:?} loses the wake-up");
            }
            // next permutation
            let Some(i) = (0..5).rev().find(|&i| perm[i] < perm[i + 1]) else { break };
            let j = (i + 1..6).rev().find(|&j| perm[j] > perm[i]).unwrap();
            perm.swap(i, j);
            perm[i + 1..].reverse();
        }
        assert_eq!(found, 90, "6!/2^3 schedules");
    }
}
