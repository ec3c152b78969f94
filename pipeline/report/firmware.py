"""The report's firmware section: timing of the compiled firmware in simavr.

Renders the JSON of ``benchmarks/bench_firmware.py --out`` (the DVC stage
``firmware_timing``) as Markdown for ``rwp report``.
"""

from __future__ import annotations

from typing import Any

LAW_NAMES = {"pd": "PD", "smc": "SMC", "pid": "PID"}


def per_law(section: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """``{label: stats}`` of a rate section, ``label`` the law or ``"<law>, <estimator>"``.

    The benchmark writes ``{law: stats}``, or ``{estimator: {law: stats}}`` when it times each
    estimator the host can choose (protocol v2).
    """
    out: dict[str, dict[str, Any]] = {}
    for key, value in section.items():
        if "period_work_cycles_mean" in value:
            out[key] = value
        else:
            for law, stats in value.items():
                out[f"{law}, {key}"] = stats
    return out


def _name(label: str) -> str:
    law, _, est = label.partition(", ")
    return LAW_NAMES.get(law, law) + (f" ({est})" if est else "")


def measured_when(t: dict[str, Any]) -> list[str]:
    """When and from which build the timing was measured; a loud line when that build is not today's."""
    m = t.get("measurement")
    if not m:
        return ["Measured: build and date not recorded.", ""]
    lines = [f"Measured {m['measured_at']} from commit `{m['git_commit']}` ({m['compiler']}).", ""]
    if not m.get("current", True):
        lines += [f"**Warning: {m['stale_reason']}.**", ""]
    return lines


def markdown(t: dict[str, Any]) -> str:
    """The section, from the benchmark's result ``t``."""
    r500 = per_law(t["rate_500hz"])
    lines = ["## Firmware timing (compiled firmware on a simulated ATmega328P)", "",
             f"Source: **{t['source']}**, {t['mcu']}, `{t['elf']}` (sha256 `{t['elf_sha256'][:12]}`), "
             f"{t['trial_s']:g}-s trial per law, {t['allocation']} allocation, the params.yaml gains. "
             "Cycles counted between the sketch's markers around one control period's work "
             "(analogRead, estimator + law + allocation + PWM + telemetry frame, PWM/relay writes), "
             "every interrupt that ran meanwhile included.", "",
             *measured_when(t),
             "| law | mean cycles | worst cycles | worst / period at 500 Hz | worst / period at 1 kHz | "
             "rig_tick mean | analogRead mean |",
             "|---|---|---|---|---|---|---|"]
    for law, r in r500.items():
        lines.append(f"| {_name(law)} | {r['period_work_cycles_mean']:.0f} | "
                     f"{r['period_work_cycles_worst']} | {r['worst_fraction_at_500hz']:.0%} | "
                     f"{r['worst_fraction_at_1khz']:.0%} | {r['rig_tick_cycles_mean']:.0f} | "
                     f"{r['analogread_cycles_mean']:.0f} |")
    any_r = next(iter(r500.values()))
    lines += ["", f"Link at 500 Hz: telemetry {any_r['telemetry_bytes_s']:.0f} bytes/s, everything the rig "
              f"sent {any_r['link_bytes_s']:.0f} bytes/s = {any_r['link_fraction']:.0%} of "
              f"{t['link_limit_bytes_s']} bytes/s (8N1); frames lost "
              f"{sum(r['frames_lost'] for r in r500.values())}; received bytes never read (RX overflow) "
              f"{sum(r['rx_bytes_unread'] for r in r500.values())} at the host's heartbeat rate.", ""]
    stress = t.get("rx_stress_500hz_smc") or {}
    if stress:
        lines += ["| host sends a HEARTBEAT every | rig's bytes/s | frames lost | RX bytes never read |",
                  "|---|---|---|---|"]
        for key, r in stress.items():
            ms = key.removeprefix("heartbeat_every_").removesuffix("_ms")
            lines.append(f"| {ms} ms | {r['link_bytes_s']:.0f} | {r['frames_lost']} | {r['rx_bytes_unread']} |")
        lines.append("")
    if "rate_1khz" in t:
        r1k = per_law(t["rate_1khz"])
        worst = max(r["period_work_cycles_worst"] for r in r1k.values())
        lines += [f"Rebuilt at 1 kHz: worst period work {worst} cycles = {worst / 16000:.0%} of the 1-ms "
                  "period (it misses its period and runs late), and 19 000 bytes/s of telemetry would "
                  "exceed the link.", ""]
    verdict = "fits" if t.get("pass") else "does NOT fit"
    lines += [f"Verdict: the firmware {verdict} its default 500 Hz period.", ""]
    return "\n".join(lines)
