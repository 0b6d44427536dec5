"""deploydyn.keypath: the one key-path grammar of Scenario.get / with_changes, --set and sweeps."""

from __future__ import annotations

import copy

import deploydyn as dd
import pytest
from deploydyn import keypath
from deploydyn.sweeps import canonical_key

#: A nested scenario-like dict with an array of tables whose elements have a name.
DOC = {
    "simulation": {"method": "rk4", "step_s": 0.01},
    "initial": {"rate_rel_orbital_rad_s": [0.0, 0.1, 0.2]},
    "spacecraft": {"inertia_kgm2": [[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 6.0]]},
    "antenna": None,
    "bodies": [
        {"name": "panel_px", "angle_deg": 10.0, "axis": [0.0, 1.0, 0.0]},
        {"name": "antenna", "law": {"kind": "septic", "duration_s": 300.0}},
        {"name": "panel +x", "angle_deg": 5.0},
    ],
}


@pytest.mark.parametrize(
    ("text", "names", "index", "canon"),
    [
        ("simulation", ("simulation",), (), "simulation"),
        ("simulation.method", ("simulation", "method"), (), "simulation.method"),
        ("  initial.rate_rel_orbital_rad_s[ 0 ] ", ("initial", "rate_rel_orbital_rad_s"), (0,),
         "initial.rate_rel_orbital_rad_s[0]"),
        ("spacecraft.inertia_kgm2[1][2]", ("spacecraft", "inertia_kgm2"), (1, 2), "spacecraft.inertia_kgm2[1][2]"),
        ("bodies.panel_px.angle_deg", ("bodies", "panel_px", "angle_deg"), (), "bodies.panel_px.angle_deg"),
        ("bodies.antenna.law.duration_s", ("bodies", "antenna", "law", "duration_s"), (),
         "bodies.antenna.law.duration_s"),
        ('bodies."panel +x".angle_deg', ("bodies", "panel +x", "angle_deg"), (), 'bodies."panel +x".angle_deg'),
        ('bodies."panel_px".axis[1]', ("bodies", "panel_px", "axis"), (1,), "bodies.panel_px.axis[1]"),
        ("a-b.c_d", ("a-b", "c_d"), (), "a-b.c_d"),
    ],
)
def test_parse_and_canonical_form(text, names, index, canon):
    kp = keypath.parse(text)
    assert kp.names == names
    assert kp.segments[-1].index == index
    assert str(kp) == canon == keypath.canonical(text)
    assert keypath.parse(str(kp)) == keypath.KeyPath(kp.segments, str(kp))  # canonical form round-trips


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", ": is not a key path (it is empty); allowed: table.key or table.key[index]"),
        ("simulation..method", "simulation..method: is not a key path (a name is missing at character 12)"),
        ("simulation.", "simulation.: is not a key path (a name is missing at character 12)"),
        (".method", ".method: is not a key path (a name is missing at character 1)"),
        ("1simulation.method", "is not a key path ('1' at character 1 cannot start a name"),
        ("simulation.method[x]", "simulation.method[x]: is not a key path (the index at character 18 is not [integer])"),
        ("simulation.method[-1]", "(the index at character 18 is not [integer])"),
        ("simulation.method[0", "(the index at character 18 is not [integer])"),
        ("simulation method", "(unexpected ' ' at character 11)"),
        ("simulation.method]", "(unexpected ']' at character 18)"),
        ('bodies."panel.angle_deg', '(the quote at character 8 is not closed)'),
        ('bodies."".angle_deg', '(the quoted name at character 8 is empty)'),
        ("initial[0]", "initial[0]: an index needs a key; allowed: table.key[index]"),
    ],
)
def test_bad_paths_name_the_problem_and_where(text, message):
    with pytest.raises(dd.ConfigError) as info:
        keypath.parse(text)
    assert message in str(info.value)
    assert info.value.key == text
    assert keypath.try_parse(text) is None and keypath.canonical(text) is None


def test_a_path_that_is_not_a_string():
    with pytest.raises(dd.ConfigError, match=r"^5: is not a key path \(not a string\)"):
        keypath.parse(5)


def test_get_reads_tables_vectors_and_named_elements():
    assert keypath.get(DOC, "simulation.method") == "rk4"
    assert keypath.get(DOC, "initial.rate_rel_orbital_rad_s[2]") == 0.2
    assert keypath.get(DOC, "spacecraft.inertia_kgm2[2][2]") == 6.0
    assert keypath.get(DOC, "bodies.panel_px.angle_deg") == 10.0
    assert keypath.get(DOC, "bodies.antenna.law.duration_s") == 300.0
    assert keypath.get(DOC, 'bodies."panel +x".angle_deg') == 5.0
    assert keypath.get(DOC, "bodies.panel_px.axis[1]") == 1.0
    assert keypath.get(DOC, "bodies.antenna") == DOC["bodies"][1]
    assert keypath.get(DOC, "nosuch") is None  # as Scenario.get: a missing table is None
    for bad, exc in [
        ("simulation.nosuch", KeyError),
        ("nosuch.key", KeyError),
        ("bodies.panel_mx.angle_deg", KeyError),
        ("simulation.method.x", KeyError),
        ("initial.rate_rel_orbital_rad_s[3]", IndexError),
        ("simulation.step_s[0]", TypeError),
    ]:
        with pytest.raises(exc):
            keypath.get(DOC, bad)


def test_assign_sets_a_copy_in_place():
    d = copy.deepcopy(DOC)
    value = [1.0, 2.0, 3.0]
    keypath.assign(d, "initial.rate_rel_orbital_rad_s", value)
    value[0] = 99.0
    assert d["initial"]["rate_rel_orbital_rad_s"] == [1.0, 2.0, 3.0]
    keypath.assign(d, "initial.rate_rel_orbital_rad_s[1]", 0.5)
    keypath.assign(d, "spacecraft.inertia_kgm2[0][1]", 0.25)
    keypath.assign(d, "bodies.panel_px.angle_deg", 12.5)
    keypath.assign(d, "bodies.antenna.law.duration_s", 200.0)
    keypath.assign(d, 'bodies."panel +x".angle_deg', 7.0)
    keypath.assign(d, "bodies.panel_px.axis[2]", 1.0)
    keypath.assign(d, "antenna.ring_radius_m", 15.0)  # None (rigid body): a new table
    keypath.assign(d, "orbit.altitude_m", 5e5)  # a missing table: created
    keypath.assign(d, "simulation", {"method": "dop853"})  # a whole table
    assert d["initial"]["rate_rel_orbital_rad_s"] == [1.0, 0.5, 3.0]
    assert d["spacecraft"]["inertia_kgm2"][0][1] == 0.25
    assert d["bodies"][0]["angle_deg"] == 12.5 and d["bodies"][0]["axis"] == [0.0, 1.0, 1.0]
    assert d["bodies"][1]["law"]["duration_s"] == 200.0
    assert d["bodies"][2]["angle_deg"] == 7.0
    assert d["antenna"] == {"ring_radius_m": 15.0} and d["orbit"] == {"altitude_m": 5e5}
    assert d["simulation"] == {"method": "dop853"}
    assert DOC["bodies"][0]["angle_deg"] == 10.0  # the original is untouched


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("simulation.method[0]", "simulation.method: 'rk4' is not an array; allowed: an index into an array"),
        ("initial.rate_rel_orbital_rad_s[3]",
         "initial.rate_rel_orbital_rad_s[3]: index 3 is out of range; allowed: 0..2"),
        ("simulation.nosuch[0]", "simulation.nosuch[0]: cannot index the missing key simulation.nosuch"),
        ("simulation.step_s.x", "simulation.step_s: 0.01 is not a table; allowed: a table of keys"),
        (
            "bodies.panel_mx.angle_deg",
            (
                "bodies.panel_mx.angle_deg: bodies has no element named 'panel_mx' (did you mean 'panel_px'?); "
                "allowed: panel_px, antenna, panel +x"
            ),
        ),
        ("initial.rate_rel_orbital_rad_s.x", "initial.rate_rel_orbital_rad_s: [0.0, 0.1, 0.2] is not a table"),
    ],
)
def test_assign_errors_name_the_path(path, message):
    with pytest.raises(dd.ConfigError) as info:
        keypath.assign(copy.deepcopy(DOC), path, 1.0)
    assert str(info.value) == message or str(info.value).startswith(message)


def test_duplicate_element_names_are_refused():
    d = {"bodies": [{"name": "p", "x": 1.0}, {"name": "p", "x": 2.0}]}
    with pytest.raises(dd.ConfigError, match="bodies has 2 elements named 'p'; allowed: unique names"):
        keypath.assign(d, "bodies.p.x", 3.0)


def test_leaf_paths_lists_values_by_element_name():
    assert list(keypath.leaf_paths(DOC)) == [
        "simulation.method",
        "simulation.step_s",
        "initial.rate_rel_orbital_rad_s",
        "spacecraft.inertia_kgm2",
        "bodies.panel_px.angle_deg",
        "bodies.panel_px.axis",
        "bodies.antenna.law.kind",
        "bodies.antenna.law.duration_s",
        'bodies."panel +x".angle_deg',
    ]


def test_set_assignments():
    assert keypath.parse_assignment(" simulation.method = dop853") == ("simulation.method", "dop853")
    assert keypath.parse_assignment("initial.rate_rel_orbital_rad_s=[0, 0.1, 0]") == (
        "initial.rate_rel_orbital_rad_s",
        [0, 0.1, 0],
    )
    assert keypath.parse_assignment("a.b=1e-3") == ("a.b", 1e-3)
    with pytest.raises(dd.ConfigError, match=r"^--set 'simulation.method': has no '=' and no value; allowed: KEY.PATH=VALUE, e.g. "):
        keypath.parse_assignment("simulation.method")


def test_scenario_paths_behave_as_before():
    sc = dd.Scenario.paper()
    assert sc.get(" simulation.method ") == sc.get("simulation.method") == sc["simulation"]["method"]
    assert sc.get("initial.rate_rel_orbital_rad_s[ 1 ]") == sc["initial"]["rate_rel_orbital_rad_s"][1]
    new = sc.with_changes({"initial.rate_rel_orbital_rad_s[1]": 0.01, "simulation.method": "dop853"})
    assert new.get("initial.rate_rel_orbital_rad_s[1]") == 0.01 and new.get("simulation.method") == "dop853"
    assert sc.with_changes({"antenna": None}).rigid
    with pytest.raises(KeyError):
        sc.get("simulation.nosuch")
    with pytest.raises(dd.ConfigError, match="an index needs a key"):
        sc.get("simulation[0]")
    with pytest.raises(dd.ConfigError, match=r"^simulation\.\.method: is not a key path"):
        sc.with_changes({"simulation..method": 1})
    with pytest.raises(dd.ConfigError, match=r"index 3 is out of range; allowed: 0\.\.2"):
        sc.with_changes({"initial.rate_rel_orbital_rad_s[3]": 0.0})


def test_sweep_keys_use_the_same_grammar():
    assert canonical_key("initial.rate_rel_orbital_rad_s[ 0 ]") == "initial.rate_rel_orbital_rad_s[0]"
    assert canonical_key(" deployment.duration_s ") == "deployment.duration_s"
    assert canonical_key("bodies.antenna.law.duration_s") == "bodies.antenna.law.duration_s"
    for bad in ("deployment", "initial[0].rate", "a..b", "1a.b", 3):
        assert canonical_key(bad) is None
