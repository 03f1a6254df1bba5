"""Self-contained HTML reports (``report.html``) of ``rlv sim``, ``rlv hil run`` and ``rlv montecarlo`` output
folders: summary, criteria met or not, embedded plots, mode timeline and events, the manifest.  No network: one
file, inline style, base64 PNG, inline SVG."""
from ground_sim.report.campaign import write_campaign_report
from ground_sim.report.flight import flight_criteria, write_hil_report, write_sim_report

__all__ = ["write_sim_report", "write_hil_report", "write_campaign_report", "flight_criteria"]
