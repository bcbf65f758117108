"""The writer: deterministic, order- and comment-keeping, canonical values only on request, atomic on disk."""

from __future__ import annotations

import os
import stat

import pytest
from lxml import etree

from mtlx_core import write as write_mod
from mtlx_core.model import Comment, Document, make_element
from mtlx_core.read import read_file, read_string
from mtlx_core.write import escape_attr, to_string, write_bytes_atomic, write_file
from tests.conftest import DATA, SAMPLES

ORDERED = """<?xml version="1.0"?>
<!-- prolog comment -->
<materialx version="1.39" zz="last-looking" aa="first-looking">
  <!-- before the graph -->
  <nodegraph xpos="1" name="g" ypos="2">
    <output type="float" name="out" nodename="c" />
    <!-- inside, between an output and a node -->
    <constant type="float" name="c">
      <input value="0.5" type="float" name="value" />
    </constant>
  </nodegraph>
  <constant name="b" type="float" />
  <constant name="a" type="float" />
</materialx>
<!-- epilog comment -->
"""


def _tmp_leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# -- determinism and order -----------------------------------------------------------------------------------------
def test_same_model_gives_the_same_bytes():
    doc = read_string(ORDERED)
    assert to_string(doc) == to_string(doc)


@pytest.mark.parametrize("name", sorted(p.name for p in SAMPLES.glob("*.mtlx")))
def test_two_reads_of_one_file_write_identical_bytes(tmp_path, name):
    a, b = tmp_path / "a.mtlx", tmp_path / "b.mtlx"
    write_file(read_file(SAMPLES / name), a)
    write_file(read_file(SAMPLES / name), b)
    assert a.read_bytes() == b.read_bytes()
    # Writing what was written changes nothing: the output is a fixed point.
    write_file(read_file(a), b)
    assert a.read_bytes() == b.read_bytes()


def test_samples_are_written_back_byte_for_byte():
    # The samples use the writer's own layout, so a lossless writer reproduces them exactly.
    for path in SAMPLES.glob("*.mtlx"):
        assert to_string(read_file(path)) == path.read_text(), path.name


def test_attribute_order_child_order_and_comments_are_kept():
    text = to_string(read_string(ORDERED))
    assert text == ORDERED


def test_namespace_declarations_are_written():
    doc = read_file(DATA / "include" / "main.mtlx")
    assert 'xmlns:xi="http://www.w3.org/2001/XInclude"' in to_string(doc).splitlines()[3]
    default = read_string('<materialx xmlns="urn:example" version="1.39" />')
    assert read_string(to_string(default)) == default


def test_output_is_well_formed_xml_with_the_same_attributes():
    doc = read_string(ORDERED)
    root = etree.fromstring(to_string(doc).encode())
    assert list(root.attrib.items()) == [("version", "1.39"), ("zz", "last-looking"), ("aa", "first-looking")]
    assert [el.get("name") for el in root.iter("constant")] == ["c", "b", "a"]


@pytest.mark.parametrize("value", ['a"b', "a<b>c", "a&b", "tab\there", "new\nline", "cr\rhere", "it's", "&amp;",
                                   "]]>", "\u00e9\u4e2d\U0001f600"])
def test_attribute_values_are_escaped_and_read_back_unchanged(value):
    doc = Document(attrs={"version": "1.39"})
    make_element("constant", {"name": "c", "doc": value}, doc)
    again = read_string(to_string(doc), strict=True)
    assert again.child("c").get("doc") == value


def test_escape_attr():
    assert escape_attr('<&">\n\r\t') == "&lt;&amp;&quot;>&#10;&#13;&#9;"


def test_element_text_is_escaped_and_kept():
    doc = Document()
    make_element("doc", {"name": "d"}, doc).text = "a < b & c > d"
    text = to_string(doc)
    assert "<doc name=\"d\">a &lt; b &amp; c &gt; d</doc>" in text
    assert read_string(text, strict=True) == doc


def test_carriage_return_in_text_survives():
    doc = read_string('<materialx><doc name="d">a&#13;b</doc></materialx>')
    assert doc.child("d").text == "a\rb"
    assert read_string(to_string(doc)).child("d").text == "a\rb"


def test_a_double_hyphen_in_a_comment_is_made_writable():
    doc = Document()
    doc.add(Comment("a--b"))
    again = read_string(to_string(doc), strict=True)
    assert again.children[0].text == "a- -b"


@pytest.mark.parametrize("text", ["a---b", "----", "ends with -", "-"])
def test_any_comment_text_is_written_as_well_formed_xml(text):
    doc = Document()
    doc.add(Comment(text))
    again = read_string(to_string(doc), strict=True)
    assert "--" not in again.children[0].text and not again.children[0].text.endswith("-")


def test_indentation_stops_growing_past_64_levels():
    doc = read_string("<materialx>" + '<nodegraph name="g">' * 200 + "</nodegraph>" * 200 + "</materialx>")
    lines = to_string(doc).splitlines()
    assert max(len(line) - len(line.lstrip(" ")) for line in lines) == 128
    assert read_string("\n".join(lines)) == doc


def test_any_element_can_be_written_on_its_own():
    graph = read_file(SAMPLES / "nested_seed.mtlx").descendant("parentNG/childNG")
    text = to_string(graph)
    assert text.startswith('<nodegraph name="childNG">\n') and "<?xml" not in text
    assert "parentNGOutput" not in text


def test_the_xml_declaration_is_kept_or_left_out_as_read():
    assert to_string(read_string("<materialx />")) == "<materialx />\n"
    assert to_string(read_string('<?xml version="1.0" encoding="UTF-8"?><materialx />')).startswith(
        '<?xml version="1.0" encoding="UTF-8"?>\n')


def test_a_latin1_document_is_written_as_utf8_that_reads_back_the_same(tmp_path):
    doc = read_file(DATA / "hostile" / "latin1_declared.mtlx")
    assert doc.get("doc") == "caf\u00e9"
    out = tmp_path / "out.mtlx"
    write_file(doc, out)
    assert read_file(out).get("doc") == "caf\u00e9"


# -- canonical values ----------------------------------------------------------------------------------------------
CANON = """<materialx version="1.39">
  <constant name="c" type="color3" uimin="0.0, 0.00, 0" doc="1.0, 0.50, 2">
    <input name="value" type="color3" value="1.0, 0.50, 2" />
    <input name="f" type="float" value="0.50" />
    <input name="i" type="integer" value="007" />
    <input name="b" type="boolean" value="1" />
    <input name="s" type="string" value="1.0, 0.50" />
    <input name="file" type="filename" value="tex/1.0.png" />
    <input name="v" type="vector2" value="-0.0,1e3" />
    <input name="fa" type="floatarray" value="1.0,2.50, 3" />
    <input name="bad" type="color3" value="not, a, colour" />
    <input name="untyped" value="1.0" />
  </constant>
</materialx>
"""


def test_values_keep_their_spelling_by_default():
    doc = read_string(CANON)
    text = to_string(doc)
    for spelling in ('value="1.0, 0.50, 2"', 'value="0.50"', 'value="007"', 'value="-0.0,1e3"'):
        assert spelling in text
    assert to_string(doc, canonical_values=False) == text


def test_canonical_values_respell_numbers_only_when_asked():
    doc = read_string(CANON)
    text = to_string(doc, canonical_values=True)
    again = read_string(text)
    values = {i.name: i.value for i in again.descendant("c").inputs()}
    assert values == {"value": "1, 0.5, 2", "f": "0.5", "i": "7", "b": "true", "s": "1.0, 0.50", "file": "tex/1.0.png",
                      "v": "0, 1000", "fa": "1, 2.5, 3", "bad": "not, a, colour", "untyped": "1.0"}
    # Only value= is a value; other attributes keep their text even when they hold numbers.
    assert again.descendant("c").get("uimin") == "0.0, 0.00, 0" and again.descendant("c").get("doc") == "1.0, 0.50, 2"
    # The model itself is untouched: canonical spelling happens on the way out.
    assert doc.descendant("c/value").value == "1.0, 0.50, 2"
    assert to_string(again, canonical_values=True) == text


def test_write_file_canonical_values(tmp_path):
    out = tmp_path / "c.mtlx"
    write_file(read_string(CANON), out, canonical_values=True)
    assert 'value="1, 0.5, 2"' in out.read_text()
    write_file(read_string(CANON), out)
    assert 'value="1.0, 0.50, 2"' in out.read_text()


# -- atomic writes -------------------------------------------------------------------------------------------------
def test_write_file_writes_utf8_and_returns_the_path(tmp_path):
    out = tmp_path / "out.mtlx"
    assert write_file(read_file(SAMPLES / "nested_seed.mtlx"), out) == out
    assert out.read_bytes() == (SAMPLES / "nested_seed.mtlx").read_bytes()
    assert _tmp_leftovers(tmp_path) == []


def test_failed_rename_leaves_the_original_untouched_and_no_temp_file(tmp_path, monkeypatch):
    out = tmp_path / "doc.mtlx"
    out.write_bytes(b"ORIGINAL")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(write_mod.os, "replace", broken_replace)
    with pytest.raises(OSError, match="No space"):
        write_file(read_file(SAMPLES / "nested_seed.mtlx"), out)
    assert out.read_bytes() == b"ORIGINAL"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["doc.mtlx"]


def test_failure_midway_through_writing_leaves_the_original_and_no_temp_file(tmp_path, monkeypatch):
    out = tmp_path / "doc.mtlx"
    out.write_bytes(b"ORIGINAL")
    real_fdopen = os.fdopen

    class HalfWriter:
        """Writes half of what it is given, then fails: a disk filling up mid-write."""

        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

        def write(self, data):
            self.fh.write(data[: len(data) // 2])
            self.fh.flush()
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(write_mod.os, "fdopen", lambda fd, mode: HalfWriter(real_fdopen(fd, mode)))
    with pytest.raises(OSError, match="No space"):
        write_file(read_file(SAMPLES / "nested_seed.mtlx"), out)
    assert out.read_bytes() == b"ORIGINAL"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["doc.mtlx"]


def test_failed_fsync_of_a_new_file_leaves_nothing(tmp_path, monkeypatch):
    def broken_fsync(fd):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(write_mod.os, "fsync", broken_fsync)
    with pytest.raises(OSError):
        write_file(read_file(SAMPLES / "nested_seed.mtlx"), tmp_path / "new.mtlx")
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_midway_also_cleans_up(tmp_path, monkeypatch):
    out = tmp_path / "doc.mtlx"
    out.write_bytes(b"ORIGINAL")

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(write_mod.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_bytes_atomic(b"new", out)
    assert out.read_bytes() == b"ORIGINAL" and _tmp_leftovers(tmp_path) == []


def test_the_temp_file_is_written_in_the_target_folder_then_renamed(tmp_path, monkeypatch):
    seen = []
    real_replace = os.replace

    def spy(src, dst):
        seen.append((os.path.dirname(src), os.path.basename(src), os.fspath(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(write_mod.os, "replace", spy)
    out = tmp_path / "doc.mtlx"
    write_bytes_atomic(b"data", out)
    ((folder, name, dst),) = seen
    assert folder == str(tmp_path) and name.startswith(".doc.mtlx.") and name.endswith(".tmp")
    assert dst == str(out) and out.read_bytes() == b"data"


def test_writing_over_a_directory_fails_cleanly(tmp_path):
    target = tmp_path / "folder"
    target.mkdir()
    with pytest.raises(OSError):
        write_bytes_atomic(b"data", target)
    assert target.is_dir() and _tmp_leftovers(tmp_path) == []


def test_writing_into_a_missing_folder_raises(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_bytes_atomic(b"data", tmp_path / "missing" / "doc.mtlx")


def test_backup_keeps_the_previous_content(tmp_path):
    out = tmp_path / "doc.mtlx"
    out.write_bytes(b"VERSION 1")
    write_file(read_file(SAMPLES / "nested_seed.mtlx"), out, backup=True)
    assert (tmp_path / "doc.mtlx.bak").read_bytes() == b"VERSION 1"
    assert out.read_bytes() == (SAMPLES / "nested_seed.mtlx").read_bytes()
    write_bytes_atomic(b"VERSION 3", out, backup=True)
    assert (tmp_path / "doc.mtlx.bak").read_bytes() == (SAMPLES / "nested_seed.mtlx").read_bytes()


def test_no_backup_unless_asked_and_none_for_a_new_file(tmp_path):
    out = tmp_path / "doc.mtlx"
    write_bytes_atomic(b"one", out, backup=True)
    write_bytes_atomic(b"two", out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["doc.mtlx"]


def test_an_existing_files_permissions_are_kept(tmp_path):
    out = tmp_path / "doc.mtlx"
    out.write_bytes(b"x")
    out.chmod(0o640)
    write_bytes_atomic(b"y", out)
    assert stat.S_IMODE(out.stat().st_mode) == 0o640


def test_a_new_file_gets_the_umask_permissions_not_the_temp_files(tmp_path):
    out = tmp_path / "doc.mtlx"
    old = os.umask(0o022)
    try:
        write_bytes_atomic(b"y", out)
    finally:
        os.umask(old)
    # mkstemp creates 0600; a new document should be readable like any file the user saves.
    assert stat.S_IMODE(out.stat().st_mode) == 0o644


def test_relative_path_in_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_bytes_atomic(b"here", "doc.mtlx")
    assert (tmp_path / "doc.mtlx").read_bytes() == b"here"
