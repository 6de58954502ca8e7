"""The house as docs/layout.md draws it: every module of the package in exactly one room of the
page's table, and no module importing (at its top or inside a function) from a floor above its
own. The page is the test's data, so it cannot go stale without this failing."""

from __future__ import annotations

import pytest

from dct_cosim.docsite.house import floor_of, floors, imported, modules, room_modules


def test_every_module_is_in_one_room_of_the_page():
    known, rows = modules(), floors()
    assert [floor for floor, _ in rows][:2] == ["ground", "the controller"]
    placed = floor_of(known, rows)
    missing = sorted(set(known) - set(placed))
    assert not missing, f"modules docs/layout.md does not place: {missing}"
    listed = [name for _, rooms in rows for room in rooms if not room.endswith("/")
              for name in room_modules(room, known)]
    assert len(listed) == len(set(listed)), "a module is in two rooms of docs/layout.md"


def test_no_module_imports_from_a_floor_above_its_own():
    known, rows = modules(), floors()
    floor, names = floor_of(known, rows), [name for name, _ in rows]
    upward = []
    for name, path in sorted(known.items()):
        if name not in floor:  # (the test above names it)
            continue
        for target in sorted(imported(path, known)):
            if target in floor and floor[target] > floor[name]:
                upward.append(f"{name} ({names[floor[name]]}) imports {target} ({names[floor[target]]})")
    assert not upward, "\n".join(upward)


def test_a_room_the_page_names_that_is_no_module_is_named(tmp_path):
    page = tmp_path / "layout.md"
    page.write_text("| floor | rooms |\n| --- | --- |\n| ground | `files.py`, `nowhere.py` |\n")
    with pytest.raises(LookupError, match=r"nowhere\.py \(ground\): no such module"):
        floor_of(modules(), floors(page))
