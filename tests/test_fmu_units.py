"""FMU units: the parser gives the SI exponents the hand-written table of round 2 gave, a
parametrization's units are spelled the FMI way, and the estimated parameters carry theirs
(ch9's p1..p4 are kg m^2, not 1)."""

import xml.etree.ElementTree as ET
import zipfile

import pytest

from tarek.fmu.units import base_units, fmi_unit, squared_per_second

ROUND_2_TABLE = {
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "rad/s2": {"rad": "1", "s": "-2"},
    "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "1/s": {"s": "-1"},
    "1/s2": {"s": "-2"},
    "1/s3": {"s": "-3"},
    "N.m.s/rad": {"kg": "1", "m": "2", "s": "-1", "rad": "-1"},
    "rad2": {"rad": "2"},
    "N2.m2.s": {"kg": "2", "m": "4", "s": "-3"},
    "s": {"s": "1"},
    "1": {},
}


def test_the_unit_parser_agrees_with_the_round_2_table_and_refuses_what_it_cannot_read():
    for unit, exponents in ROUND_2_TABLE.items():
        assert base_units(unit) == dict(sorted(exponents.items())), unit
    assert base_units("kg.m2") == {"kg": "1", "m": "2"} and base_units("kg2.m4/s") == {"kg": "2", "m": "4", "s": "-1"}
    with pytest.raises(ValueError, match="cannot read 'furlong'"):
        base_units("furlong/s")
    assert fmi_unit("kg m^2") == "kg.m2" and fmi_unit("kg m") == "kg.m" and fmi_unit("ln sqrt(kg)") == "1"
    assert squared_per_second("kg.m2") == "kg2.m4/s" and squared_per_second("1") == "1/s"


def test_the_estimated_parameters_carry_their_units_and_angles_show_in_degrees(fmus):
    with zipfile.ZipFile(fmus["ch9_tarek"][0]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    for name in ("theta_hat[1]", "theta_0[4]"):
        assert variables[name].find("Real").get("unit") == "kg.m2", name
    assert variables["Q2[2]"].find("Real").get("unit") == "kg2.m4/s"
    assert variables["q_meas[1]"].find("Real").get("displayUnit") == "deg"
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    assert units["rad"].find("DisplayUnit").get("name") == "deg"
    assert float(units["rad/s"].find("DisplayUnit").get("factor")) == pytest.approx(57.29577951308232)
    assert [c.get("name") for c in root.find("LogCategories")] == ["logStatusError", "logStatusDiscard"]


@pytest.mark.parametrize("version", [2, 3])
def test_angles_speeds_accelerations_and_torques_have_declared_types(fmus, fmus3, version):
    """Every variable in rad, rad/s, rad/s2 or N.m names its quantity's type (Angle,
    AngularVelocity, AngularAcceleration, Torque), whose unit is the variable's; the others none."""
    for path in (fmus if version == 2 else fmus3)["ch9_tarek"]:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        if version == 2:
            types = {t.get("name"): t.find("Real") for t in root.find("TypeDefinitions")}
            reals = [v.find("Real") for v in root.iter("ScalarVariable") if v.find("Real") is not None]
        else:
            types = {t.get("name"): t for t in root.find("TypeDefinitions")}
            reals = list(root.iter("Float64"))
        quantity = {"rad": "Angle", "rad/s": "AngularVelocity", "rad/s2": "AngularAcceleration", "N.m": "Torque"}
        typed = [r for r in reals if r.get("unit") in quantity]
        assert typed and all(r.get("declaredType") == quantity[r.get("unit")] for r in typed)
        assert all(types[r.get("declaredType")].get("unit") == r.get("unit") for r in typed)
        assert all(r.get("declaredType") is None for r in reals if r.get("unit") not in quantity)
        assert all(types[t].get("quantity") == t for t in types)
