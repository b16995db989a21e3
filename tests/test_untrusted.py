"""`joinjax.untrusted.load_yaml`: duplicate keys are compared as the loader builds them (review s18 A11)."""

from __future__ import annotations

import pytest
import yaml

from joinjax import untrusted
from joinjax.untrusted import InputError, load_yaml

# pairs of keys written differently that build one key of the Python dict (1 == 1.0 == True)
SAME_KEY = [("1", "0x1"), ("1", "1.0"), ("1", "01"), ("1", "true"), ("true", "True"), ("false", "0"),
            ("~", "null"), ("null", "Null"), (".nan", ".NaN"), ("1_000", "1000"),
            ("2001-12-14 21:59:43.10 -5", "2001-12-15T02:59:43.1Z")]  # fmt: skip


@pytest.mark.parametrize("first, second", SAME_KEY)
def test_keys_that_build_the_same_value_are_duplicates(first, second):
    # the check compared the raw text: 1 and 0x1 merged silently, the last value kept
    text = f"{first}: a\n{second}: b\n"
    assert len(yaml.safe_load(text)) == 1 or first == ".nan"  # PyYAML's own reading: one key (NaN: two no lookup finds)
    with pytest.raises(InputError, match=f"duplicate key '{second}' \\(line 2\\), the same key as '{first}'") as info:
        load_yaml(text)
    assert info.value.field == second
    # quoted, the second key is a string: two keys, read as PyYAML reads them
    quoted = f"{first}: a\n'{second}': b\n"
    assert load_yaml(quoted) == yaml.safe_load(quoted) and len(load_yaml(quoted)) == 2


def test_keys_compared_by_value_in_nested_and_merged_mappings_and_unhashable_keys():
    with pytest.raises(InputError, match="duplicate key '0x1' \\(line 3\\)"):
        load_yaml("outer:\n  1: a\n  0x1: b\n")
    # a key of the mapping overrides a merged one however it is written (YAML's merge rule)
    merged = "base: &b {1: x, 2: y}\nc:\n  <<: *b\n  0x1: z\n"
    assert load_yaml(merged) == yaml.safe_load(merged) == {"base": {1: "x", 2: "y"}, "c": {1: "z", 2: "y"}}
    with pytest.raises(InputError, match="unhashable key"):  # a list key: the constructor's own refusal
        load_yaml("? [1, 2]\n: a\n")
    # a key value that cannot be hashed is compared by its text (not a crash)
    as_list = lambda k: [k.value]  # noqa: E731 - stands for a constructor building an unhashable key
    with pytest.raises(InputError, match="duplicate key 'a' \\(line 3\\)"):
        untrusted._no_duplicate_keys(yaml.compose("a: 1\nb: 2\na: 3\n"), None, as_list)
    untrusted._no_duplicate_keys(yaml.compose("a: 1\nb: 2\n"), None, as_list)
