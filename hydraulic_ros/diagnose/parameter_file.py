"""The parameter file a diagnosis ends with (``hydraulic-diagnose --write-params``): the
recalibrated model, the named effects' parameters and the sensor artefacts, as a ROS parameter
file that the nodes load after the base configuration."""
from __future__ import annotations

from .effects.base import parameter_name


def _fmt(x) -> str:
    return f"{x:.4g}" if isinstance(x, (float, int)) and not isinstance(x, bool) else str(x)


def written_parameters(ev, chosen, supply=None) -> dict:
    """The parameter set the diagnosis ends with, as PlantParameters names.

    Parameters
    ----------
    ev : Evaluator
        The recording's evaluator (its recalibrated model and the mains hum found).
    chosen : Candidate or None
        The named candidate: its extension parameters and the calibration re-fitted beside it. An
        ambiguous or unexplained verdict (None) writes the recalibration only.
    supply : dict, optional
        The recorded-``p_s`` test (:func:`.supply.analyse_supply`); a supply effect named there (when
        it is the verdict: ``chosen`` None) adds its parameters (``supply_droop``;
        ``supply_ripple_amplitude``, ``_frequency``, ``_phase``).

    Returns
    -------
    dict
        ``plant`` (every PlantParameters value), ``sensor`` (non-neutral sensor artefacts and the
        mains hum by name), ``effect_parameters`` (the names the named effect set) and
        ``recalibrated_with_effect``.
    """
    params, art = (chosen.fit_result.params, chosen.fit_result.art) if chosen else ev.cal
    out = {"plant": params.to_dict(), "sensor": art.to_parameters(), "effect_parameters": [],
           "recalibrated_with_effect": {}}
    if chosen:
        comps = chosen.components or [(chosen.definition, chosen.variant)]
        targets = [p.target for _, v in comps for p in v.params] + [t for _, v in comps for t, _ in v.fixed]
        out["effect_parameters"] = sorted({parameter_name(t) for t in targets if t.startswith("plant:") or t == "payload"})
        out["recalibrated_with_effect"] = dict(chosen.recalibrated)
    named = (supply or {}).get("named")
    if chosen is None and named:
        plant = ({"supply_droop": named["params"]["supply_droop"]} if named["effect"] == "supply_pressure_drop" else
                 {f"supply_ripple_{k}": named["params"][k] for k in ("amplitude", "frequency", "phase")})
        out["plant"].update(plant)
        out["effect_parameters"] = sorted(plant)
    for c, h in ev.model.hum.items():
        out["sensor"][f"mains_hum_{c}_amplitude"] = float(h["amplitude_pa"])
        out["sensor"][f"mains_hum_{c}_frequency"] = float(h["frequency_hz"])
        out["sensor"][f"mains_hum_{c}_phase"] = float(h["phase_rad"])
    return out


def parameter_file_contents(rep: dict, source: str = "") -> tuple[dict, dict, str]:
    """(values, comments, header) of the parameter file of a report (``Diagnosis.to_json()``): every
    PlantParameters value (recalibrated, plus a named effect's extension parameters), then the
    sensor artefacts found (pressure sensor offset/gain, position sensor lag, mains hum) under their
    own names."""
    pars = rep["parameters"]
    values = dict(pars["plant"])
    comments = {}
    for k, d in rep.get("calibration", {}).items():
        lo, hi = d["ci95"]
        comments[k] = f"recalibrated (nominal {d['nominal']:.6g}, 95 % {_fmt(lo)} .. {_fmt(hi)})"
    for k in pars.get("recalibrated_with_effect", {}):
        comments[k] = f"recalibrated with the named effect (nominal {rep['calibration'][k]['nominal']:.6g})"
    v = rep["verdict"]
    for k in pars.get("effect_parameters", []):
        comments[k] = f"effect {v['effect']} (named by the diagnosis)"
    for k, x in pars.get("sensor", {}).items():
        values[k] = x
        comments[k] = "sensor artefact (not a plant parameter): correct the measurement with it"
    header = (f"Parameters from hydraulic-diagnose {source}\nverdict: {v['effect']}: {v['statement'][:300]}\n"
              "Load after the base configuration: --params-file config/hydraulic_ros.yaml --params-file THIS")
    return values, comments, header


def write_parameters(path: str, rep: dict, source: str = "") -> None:
    """Write the diagnosis' parameter file (ROS parameter-file layout, floats YAML reads as floats)."""
    from ..model.parameters import write_parameter_file

    values, comments, header = parameter_file_contents(rep, source)
    write_parameter_file(path, values, comments=comments, header=header)
