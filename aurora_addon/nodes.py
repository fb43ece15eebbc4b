# SPDX-License-Identifier: GPL-3.0-or-later
"""Shader-node arithmetic written as code, and the atmospheric-extinction chain.

The sky and the aurora material evaluate closed-form photometry per ray (airmass, van Rhijn
gain, moonlit sky): :class:`Expr` builds those formulas as Math / Vector Math nodes so they
read like the numpy code in ``physics/`` they mirror.
"""

from __future__ import annotations

import math

EXTINCTION_K_PREFIX = "Aurora Extinction k "
"""Name prefix of the Value nodes holding k (mag per airmass) per line; 0 turns extinction off."""


def node_tree(idblock):
    """The node tree of a material or world, switching its nodes on where Blender 4.5 has them off.

    In 4.5 a new material's or world's node tree is opt-in (``use_nodes``); in 5.x it always has one.
    """
    if idblock.node_tree is None:
        idblock.use_nodes = True
    return idblock.node_tree


class Expr:
    """Math nodes in one node tree: each call returns an output socket."""

    def __init__(self, tree, x: float = -1200.0, y: float = 600.0):
        self.tree = tree
        self.x, self.y = x, y
        self._count = 0

    def _place(self, node):
        node.location = (self.x + 160 * (self._count // 12), self.y - 70 * (self._count % 12))
        self._count += 1
        node.hide = True
        return node

    def _feed(self, socket, value):
        if isinstance(value, (int, float)):
            socket.default_value = float(value)
        else:
            self.tree.links.new(value, socket)

    def math(self, operation: str, a, b=None, c=None):
        node = self._place(self.tree.nodes.new("ShaderNodeMath"))
        node.operation = operation
        for index, value in enumerate((a, b, c)):
            if value is not None:
                self._feed(node.inputs[index], value)
        return node.outputs[0]

    def value(self, number: float, name: str | None = None):
        node = self._place(self.tree.nodes.new("ShaderNodeValue"))
        node.outputs[0].default_value = float(number)
        if name:
            node.name = node.label = name
        return node.outputs[0]

    def add(self, a, b):
        return self.math("ADD", a, b)

    def sub(self, a, b):
        return self.math("SUBTRACT", a, b)

    def mul(self, a, b):
        return self.math("MULTIPLY", a, b)

    def div(self, a, b):
        return self.math("DIVIDE", a, b)

    def pow(self, a, b):
        return self.math("POWER", a, b)

    def clamp01(self, a):
        node = self._place(self.tree.nodes.new("ShaderNodeClamp"))
        self._feed(node.inputs["Value"], a)
        node.inputs["Min"].default_value, node.inputs["Max"].default_value = 0.0, 1.0
        return node.outputs[0]

    def vector(self, operation: str, a, b=None, output: int = 0):
        node = self._place(self.tree.nodes.new("ShaderNodeVectorMath"))
        node.operation = operation
        for index, value in enumerate((a, b)):
            if value is None:
                continue
            if isinstance(value, (tuple, list)):
                node.inputs[index].default_value = tuple(float(v) for v in value)
            else:
                self.tree.links.new(value, node.inputs[index])
        return node.outputs[output]

    def scale(self, vector, factor):
        node = self._place(self.tree.nodes.new("ShaderNodeVectorMath"))
        node.operation = "SCALE"
        if isinstance(vector, (tuple, list)):
            node.inputs[0].default_value = tuple(float(v) for v in vector)
        else:
            self.tree.links.new(vector, node.inputs[0])
        self._feed(node.inputs["Scale"], factor)
        return node.outputs[0]

    def z_of(self, vector):
        node = self._place(self.tree.nodes.new("ShaderNodeSeparateXYZ"))
        self.tree.links.new(vector, node.inputs[0])
        return node.outputs[2]


def kasten_young_airmass(expr: Expr, sin_elevation):
    """X = 1 / [sin h + 0.50572 (h° + 6.07995)^−1.6364] from a socket holding sin h (≥ 0).

    The node form of :func:`physics.extinction.airmass`.
    """
    s = expr.clamp01(sin_elevation)
    h_deg = expr.mul(expr.math("ARCSINE", s), 180.0 / math.pi)
    return expr.div(1.0, expr.add(s, expr.mul(0.50572, expr.pow(expr.add(h_deg, 6.07995), -1.6364))))


def transmittance(expr: Expr, airmass, k_socket):
    """T = 10^(−0.4 k X) from sockets (or numbers) for X and k."""
    return expr.pow(10.0, expr.mul(expr.mul(-0.4, k_socket), airmass))
