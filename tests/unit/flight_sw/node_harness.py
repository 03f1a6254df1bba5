"""A flight-software node (flight_sw.hil.fsw_node.FswNode) driven in-process: datagrams go through its own
receiver and dispatch step, its commands go to a sink socket standing in for the plant (the real flight
software and guidance, a guidance thread instead of a process)."""
from __future__ import annotations

import time

from flight_sw.hil.fsw_node import FswNode, FswNodeConfig
from flight_sw.hil.link import UdpEndpoint
from flight_sw.hil.packets import PacketEncoder
from flight_sw.hil.runtime import LOOPBACK
from gnc.interfaces import SensorData
from ground_sim.scenario import first_sensor, initial_truth


class NodeHarness:
    def __init__(self, **cfg):
        self.plant = UdpEndpoint((LOOPBACK, 0))             # the sink: receives the node's ACTUATOR packets
        self.addr = tuple(self.plant.address)
        kw = dict(bind=(LOOPBACK, 0), plant=self.addr, guidance="thread", mission_max_s=300.0,
                  max_catch_up_ticks=50)
        kw.update(cfg)
        self.node = FswNode(FswNodeConfig(**kw))
        self.enc = PacketEncoder()
        self.s0 = first_sensor(initial_truth())

    def sample(self, t_s: float, valid: bool = True) -> SensorData:
        s = self.s0
        return SensorData(t_s, s.m_kg, s.r_I_m, s.v_I_m_s, s.q_BI, s.omega_B_rad_s, valid)

    def datagram(self, t_s: float, header_t_s: float | None = None) -> bytes:
        return self.enc.encode(self.sample(t_s), t_s if header_t_s is None else header_t_s)

    def feed(self, data: bytes):
        """One datagram through the node's receive path: receiver checks, then the node's dispatch step."""
        pkt = self.node.ep.receiver.process(data, self.addr)
        got = [] if pkt is None else [(pkt, self.addr)]
        self.node.dispatch(got, time.perf_counter())
        return pkt

    def close(self):
        self.node.close()
        self.plant.close()
