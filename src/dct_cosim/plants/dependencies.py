"""Structural dependencies in a generated kernel: of the outputs on the inputs and states (for
the ModelStructure) and of the state derivatives on the states (the Jacobian's pattern).

The kernel solves the algebraic variables block by block in BLT order: each block's rows
(`residual_<row>` functions) read states `y[i]` (i below MODEL_NX), algebraics solved by
earlier blocks, parameters and inputs `p[j]`; each state derivative is computed in a block of
model_derivatives of its own. A variable depends on the inputs and states its block's rows
read, directly or through the algebraics they read. What the analysis cannot place (a read of
a slot no block solves) leaves the dependencies undeclared, which reads as "depends on
everything": never a dependency missed.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import cache

_POINTER = r"\*(?:restrict )?"  # the kernel's pointer parameters may be restrict-qualified
_ROW = re.compile(rf"static (?:inline )?double residual(?:_slope)?_(\d+)\(double time, const double {_POINTER}y, "
                  rf"const double {_POINTER}p(?:, double {_POINTER}slope)?\)\n\{{(.*?)\n\}}", re.S)
_VARIABLE = re.compile(r'<ScalarVariable name="([^"]*)" valueReference="(\d+)" causality="(\w+)"')


def _int_array(kernel: str, name: str) -> list[int]:
    match = re.search(rf"const int {name}\[\] = \{{([^}}]*)\}};", kernel)
    if match is None:
        raise ValueError(f"the generated kernel has no {name}")
    return [int(v) for v in match.group(1).split(",") if v.strip()]


def kernel_constant(kernel: str, name: str) -> int:
    match = re.search(rf"const int {name} = (\d+);", kernel)
    if match is None:
        raise ValueError(f"the generated kernel has no {name}")
    return int(match.group(1))


def _slot_dependencies(kernel: str) -> Callable[[int], tuple[frozenset[int], frozenset[int]] | None]:
    """A function giving, for a Y slot, the (states, P slots) its value depends on, or None when
    the analysis cannot tell: a state depends on itself, an algebraic on what its block reads."""
    nx = kernel_constant(kernel, "MODEL_NX")
    nblocks = kernel_constant(kernel, "MODEL_NBLOCKS")
    starts, sizes = _int_array(kernel, "MODEL_BLOCK_START"), _int_array(kernel, "MODEL_BLOCK_SIZE")
    rows, solved = _int_array(kernel, "MODEL_BLOCK_ROWS"), _int_array(kernel, "MODEL_BLOCK_UNKNOWNS")
    reads: dict[int, tuple[set[int], set[int]]] = {}
    for match in _ROW.finditer(kernel):
        body = match.group(2)
        y_reads = {int(i) for i in re.findall(r"\by\[(\d+)\]", body)}
        p_reads = {int(i) for i in re.findall(r"\bp\[(\d+)\]", body)}
        previous = reads.get(int(match.group(1)), (set(), set()))
        reads[int(match.group(1))] = (previous[0] | y_reads, previous[1] | p_reads)
    block_of = {}
    for b in range(nblocks):
        for k in range(starts[b], starts[b] + sizes[b]):
            block_of[solved[k]] = b

    @cache
    def block_dependencies(b: int) -> tuple[frozenset[int], frozenset[int]] | None:
        own = {solved[k] for k in range(starts[b], starts[b] + sizes[b])}
        states: set[int] = set()
        slots: set[int] = set()
        for k in range(starts[b], starts[b] + sizes[b]):
            if rows[k] not in reads:
                return None
            y_reads, p_reads = reads[rows[k]]
            slots |= p_reads
            for i in y_reads - own:
                if i < nx:
                    states.add(i)
                elif i in block_of and block_of[i] < b:
                    earlier = block_dependencies(block_of[i])
                    if earlier is None:
                        return None
                    states |= earlier[0]
                    slots |= earlier[1]
                else:
                    return None
        return frozenset(states), frozenset(slots)

    def dependencies(slot: int) -> tuple[frozenset[int], frozenset[int]] | None:
        if slot < nx:
            return frozenset({slot}), frozenset()
        return block_dependencies(block_of[slot]) if slot in block_of else None

    return dependencies


_DERIVATIVE = re.compile(r"\{\n\s*double r\[\d+\];\n(.*?)\n\s*out\[(\d+)\] = r\[\d+\];\n\s*\}", re.S)


def jacobian_pattern(kernel: str) -> list[set[int]] | None:
    """The states each state derivative depends on (the rows of the state Jacobian's
    structural pattern), from model_derivatives, one block per derivative; None when the
    kernel is not in that form or a read cannot be placed."""
    nx = kernel_constant(kernel, "MODEL_NX")
    signature = (rf"void model_derivatives\(double time, const double {_POINTER}y, const double {_POINTER}p, "
                 rf"double {_POINTER}out\)")
    match = re.search(signature + r"\n\{(.*?)\n\}", kernel, re.S)
    if match is None:
        return None
    dependencies = _slot_dependencies(kernel)
    rows: dict[int, set[int]] = {}
    for block in _DERIVATIVE.finditer(match.group(1)):
        states: set[int] = set()
        for slot in {int(i) for i in re.findall(r"\by\[(\d+)\]", block.group(1))}:
            found = dependencies(slot)
            if found is None:
                return None
            states |= found[0]
        rows[int(block.group(2))] = states
    if sorted(rows) != list(range(nx)):
        return None
    return [rows[i] for i in range(nx)]


def jacobian_pattern_source(kernel: str) -> str:
    """C definitions of the state Jacobian's structural pattern by column, for the solver's
    column-compressed finite differences (MODEL_JACOBIAN_PATTERN 0: not known, use all columns)."""
    nx = kernel_constant(kernel, "MODEL_NX")
    pattern = jacobian_pattern(kernel)
    starts, rows = [0], []
    if pattern is not None:
        for column in range(nx):
            rows += [i for i in range(nx) if column in pattern[i]]
            starts.append(len(rows))
    else:
        starts += [0] * nx
    return ("\n/* Structural pattern of the state Jacobian by column (rows that may depend on each state),\n"
            "   found by dct-cosim build from the data flow of the blocks above. */\n"
            f"const int MODEL_JACOBIAN_PATTERN = {0 if pattern is None else 1};\n"
            f"const int MODEL_JACOBIAN_COLUMN_START[] = {{ {', '.join(map(str, starts))} }};\n"
            f"const int MODEL_JACOBIAN_ROWS[] = {{ {', '.join(map(str, rows or [0]))} }};\n")


def add_output_dependencies(description: str, kernel: str) -> str:
    """The modelDescription text with `dependencies` on each output of ModelStructure/Outputs:
    the indices of the inputs and states it depends on."""
    ny = kernel_constant(kernel, "MODEL_NY")
    variables = [(name, int(vr), causality) for name, vr, causality in _VARIABLE.findall(description)]
    index_of_vr = {vr: k + 1 for k, (_, vr, causality) in enumerate(variables) if causality != "parameter"}
    inputs = {vr: k + 1 for k, (_, vr, causality) in enumerate(variables) if causality == "input"}
    outputs_section = re.search(r"<Outputs>(.*?)</Outputs>", description, re.S)
    if outputs_section is None:
        return description
    output_indices = [int(i) for i in re.findall(r'<Unknown index="(\d+)"/>', outputs_section.group(1))]
    output_vrs = {index: variables[index - 1][1] for index in output_indices}
    dependencies_of = _slot_dependencies(kernel)

    def unknown(match: re.Match) -> str:
        index = int(match.group(1))
        vr = output_vrs[index]
        dependencies = dependencies_of(vr) if vr < ny else None
        if dependencies is None:
            return match.group(0)
        states, slots = dependencies
        indices = sorted({index_of_vr[s] for s in states if s in index_of_vr}
                         | {inputs[ny + j] for j in slots if ny + j in inputs})
        return f'<Unknown index="{index}" dependencies="{" ".join(map(str, indices))}"/>'

    body = re.sub(r'<Unknown index="(\d+)"/>', unknown, outputs_section.group(1))
    return description[:outputs_section.start(1)] + body + description[outputs_section.end(1):]
