"""BehaviorTree.CPP v4 XML: export follows BT.CPP's conventions, import reads it back, and every shipped tree
round-trips YAML -> XML -> YAML to the same tree."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

import rfgrasp_bt.cli as cli
from rfgrasp_bt.errors import InputError
from rfgrasp_bt.registry import default_registry
from rfgrasp_bt.tree import load_tree
from rfgrasp_bt.tree.btcpp import MAX_XML_BYTES, dump_tree, export_xml, import_xml, nodes_model_xml, tree_summary

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "trees").rglob("*.yaml"))
EXAMPLES = sorted((ROOT / "tests" / "data" / "examples").glob("*.yaml"))
#: what BT.CPP 4 registers itself; any other node ID must be declared in the TreeNodesModel
BTCPP_BUILTINS = {
    "Sequence", "ReactiveSequence", "SequenceWithMemory", "Fallback", "ReactiveFallback", "Parallel", "ParallelAll",
    "IfThenElse", "WhileDoElse", "Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "RetryUntilSuccessful",
    "Repeat", "KeepRunningUntilFailure", "Inverter", "ForceSuccess", "ForceFailure", "AlwaysSuccess",
    "AlwaysFailure", "SetBlackboard", "SubTree", "Timeout", "Delay", "Sleep",
}  # fmt: skip


def round_trip(path: Path, registry, tmp_path: Path) -> tuple[dict, dict]:
    document = load_tree(path, registry)
    files = import_xml(export_xml(document, registry), "export.xml", registry)
    main = tmp_path / path.name
    for name, data in files.items():
        target = main if name == next(iter(files)) else tmp_path / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(dump_tree(data), encoding="utf-8")
    return tree_summary(document), tree_summary(load_tree(main, registry))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_tree_round_trips(path: Path, tmp_path: Path) -> None:
    before, after = round_trip(path, default_registry(), tmp_path)
    assert after == before


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_documented_example_round_trips(path: Path, tmp_path: Path, registry) -> None:
    before, after = round_trip(path, registry, tmp_path)
    assert after == before


def test_a_round_trip_notices_a_changed_tree(tmp_path: Path, registry) -> None:
    before, _ = round_trip(EXAMPLES[0], registry, tmp_path)
    text = export_xml(load_tree(EXAMPLES[0], registry), registry).replace('value="sort every item"', 'value="x"')
    changed = tmp_path / "changed.yaml"
    changed.write_text(dump_tree(next(iter(import_xml(text, "x.xml", registry).values()))))
    assert tree_summary(load_tree(changed, registry)) != before


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(ROOT)))
def test_exports_follow_btcpp_conventions(path: Path) -> None:
    registry = default_registry()
    document = load_tree(path, registry)
    root = ET.fromstring(export_xml(document, registry))  # noqa: S314 - our own output
    assert root.tag == "root" and root.attrib["BTCPP_format"] == "4"
    trees = root.findall("BehaviorTree")
    assert root.attrib["main_tree_to_execute"] == document.name == trees[0].attrib["ID"]
    (model,) = root.findall("TreeNodesModel")
    declared = {element.attrib["ID"] for element in model}
    assert set(registry.names()) <= declared
    for tree in trees:
        assert len(tree) == 1  # one root node
        for node in tree.iter():
            if node is not tree:
                assert node.tag in BTCPP_BUILTINS or node.tag in declared, node.tag
            if node.tag == "SubTree":
                assert node.attrib["ID"] in {t.attrib["ID"] for t in trees} and node.attrib["ID"] in declared


def test_the_nodes_model_declares_every_skill_with_ports_types_and_descriptions() -> None:
    registry = default_registry()
    model = ET.fromstring(nodes_model_xml(registry)).find("TreeNodesModel")  # noqa: S314 - our own output
    assert model is not None
    by_id = {element.attrib["ID"]: element for element in model}
    for name in registry:
        cls = registry.get(name)
        ports = {p.attrib["name"]: p for p in by_id[name] if p.tag.endswith("_port")}
        assert set(ports) == set(cls.PORTS)
        for port_name, port in cls.PORTS.items():
            assert ports[port_name].tag == f"{port.direction}_port" and ports[port_name].attrib["type"]
            assert (ports[port_name].text or "") == port.doc
        assert by_id[name].find("MetadataFields/Metadata").attrib["description"]
    assert {"SimTimeout", "CheckEntry", "ForEach"} <= set(by_id)
    assert by_id["tag_in_gripper"].tag == "Condition" and by_id["attempt_grasp"].tag == "Action"


def test_the_explicit_node_form_imports_as_the_compact_one() -> None:
    registry = default_registry()
    compact = (
        '<root BTCPP_format="4"><BehaviorTree ID="t"><Sequence>'
        '<locate_rfid tag="E200" estimate="{estimate}"/><tag_in_gripper tag="E200"/>'
        "</Sequence></BehaviorTree></root>"
    )
    explicit = (
        '<root BTCPP_format="4"><BehaviorTree ID="t"><Control ID="Sequence">'
        '<Action ID="locate_rfid" tag="E200" estimate="{estimate}"/><Condition ID="tag_in_gripper" tag="E200"/>'
        "</Control></BehaviorTree></root>"
    )
    assert import_xml(explicit, "explicit.xml", registry) == import_xml(compact, "compact.xml", registry)


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ('<root BTCPP_format="4">\n  <BehaviorTree ID="a">\n    <Sequence>\n  </BehaviorTree>\n</root>\n', "4:5",
         "XML syntax: mismatched tag"),
        ('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;">]>\n<root BTCPP_format="4"/>\n',
         "2:", "XML with a DTD is not accepted"),
        ('<root BTCPP_format="3"><BehaviorTree ID="a"><AlwaysSuccess/></BehaviorTree></root>', "1:1",
         'expected <root BTCPP_format="4">'),
        ('<root BTCPP_format="4">\n<BehaviorTree ID="a">\n  <Sequenc/>\n</BehaviorTree>\n</root>', "3:3",
         "unknown node <Sequenc>; did you mean Sequence"),
    ],
    ids=["syntax", "entities", "format", "unknown node"],
)  # fmt: skip
def test_bad_xml_exits_2_at_its_position(use_fake_registry, tmp_path: Path, text: str, where: str, message: str):
    path = tmp_path / "bad.xml"
    path.write_text(text)
    result = CliRunner().invoke(cli.main, ["import-xml", str(path)], catch_exceptions=False)
    assert result.exit_code == 2
    assert result.output.startswith(f"{path}:{where}") and message in result.output, result.output


def test_huge_xml_is_refused(registry) -> None:
    with pytest.raises(InputError, match="larger than"):
        import_xml("<root>" + " " * MAX_XML_BYTES + "</root>", "big.xml", registry)


def test_cli_export_then_import_writes_the_subtree_files(use_fake_registry, tmp_path: Path) -> None:
    runner = CliRunner()
    xml = tmp_path / "sort_all.xml"
    exported = runner.invoke(cli.main, ["export-xml", str(EXAMPLES[-1]), "--out", str(xml)], catch_exceptions=False)
    assert exported.exit_code == 0 and xml.exists()
    no_out = runner.invoke(cli.main, ["import-xml", str(xml)], catch_exceptions=False)
    assert no_out.exit_code == 2 and "give --out FILE" in no_out.output
    out = tmp_path / "back" / "sort_all.yaml"
    imported = runner.invoke(cli.main, ["import-xml", str(xml), "--out", str(out)], catch_exceptions=False)
    assert imported.exit_code == 0, imported.output
    assert (out.parent / "pick.yaml").exists()
    assert runner.invoke(cli.main, ["validate", str(out)]).exit_code == 0
