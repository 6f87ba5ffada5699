//! A server answers each request on its client's own connection, also while clients come
//! and go and a new client takes a slot another left: a tile's answers reach the UAV that
//! asked whatever UAVs were replaced before (iceoryx2 finds a request's response connection
//! by the client's port id; docs/upstream-iceoryx2-response-slot.md is the case of a request
//! held across a replacement, which this test leaves out).

#![cfg(feature = "ipc")]

mod common;

use common::Files;
use msgs::ipc::{Bus, Limits};
use msgs::{service, Scenario, TileId};

#[test]
fn every_answer_reaches_the_client_that_asked_while_clients_come_and_go() {
    let run = format!("tresp{}", std::process::id());
    let _files = Files(run.clone());
    let s = Scenario::preset("paper-50").expect("a preset");
    let bus = Bus::new_on(&run, "responses", 0).unwrap().with_limits(Limits::for_run(1, 24, 8));
    let endpoint = service::tile_requests(&s, TileId::new(0, 0));
    let server = bus.server(&endpoint).unwrap();
    // clients by the number they send; `None` once gone
    let mut clients: Vec<Option<_>> = (0..12).map(|_| Some(bus.client(&endpoint).unwrap())).collect();
    let mut next = clients.len() as u32;
    for round in 0..6u32 {
        // every other client of this round asks, in an order that is not the slots' order
        let mut asked = Vec::new();
        for (k, c) in clients.iter().enumerate().rev() {
            if let Some(c) = c {
                if (k as u32 + round).is_multiple_of(2) {
                    let id = (k as u32) << 8 | round;
                    asked.push((id, c.request_bytes(&id.to_le_bytes()).unwrap()));
                }
            }
        }
        let mut served = 0;
        while let Some(request) = server.receive_raw().unwrap() {
            let id = u32::from_le_bytes(request.payload().try_into().expect("4 bytes"));
            request.respond_bytes(&(id ^ 0xffff_ffff).to_le_bytes()).unwrap();
            served += 1;
        }
        assert_eq!(served, asked.len(), "round {round}: every request received once");
        for (id, reply) in &asked {
            let mut answers = Vec::new();
            reply.receive_bytes(|b: &[u8]| answers.push(u32::from_le_bytes(b.try_into().expect("4 bytes")))).unwrap();
            assert_eq!(answers, vec![id ^ 0xffff_ffff], "round {round}: the answer to request {id:#x}");
        }
        drop(asked);
        // two clients go and two new ones come: the new ones take slots the old ones left
        for k in [(round as usize * 5) % clients.len(), (round as usize * 7 + 3) % clients.len()] {
            clients[k] = None;
        }
        for c in clients.iter_mut().filter(|c| c.is_none()) {
            if next < 12 + 2 * (round + 1) {
                *c = Some(bus.client(&endpoint).unwrap());
                next += 1;
            }
        }
    }
}
