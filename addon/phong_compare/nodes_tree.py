"""Node-tree helpers shared by the node setups (nodes_equation, nodes_shader, nodes_geometry):
group sockets across Blender versions, the tag that marks what the add-on generated, and the
layout of a tree's nodes. No graph logic here, so every node module may import it."""

from __future__ import annotations


def new_interface_socket(tree, name: str, in_out: str, socket_type: str):
    """A group input/output socket (Blender 4.0+ ``interface``, 3.x ``inputs``/``outputs``)."""
    if hasattr(tree, "interface"):
        return tree.interface.new_socket(name, in_out=in_out, socket_type=socket_type)
    coll = tree.inputs if in_out == "INPUT" else tree.outputs
    return coll.new(socket_type, name)


def set_interface_range(item, lo=-1.0e30, hi=1.0e30):
    for attr, v in (("min_value", lo), ("max_value", hi)):
        if hasattr(item, attr):
            setattr(item, attr, v)


TAG = "phong_compare_generated"


def tag(id_block):
    id_block[TAG] = 1


def layout(tree, dx=220.0, dy=170.0):
    """Columns by distance from the outputs (layout kept apart from the graph logic): a node's
    column is the longest path from it to a node that feeds none, found in one pass over the
    links in reverse topological order (linear in nodes and links)."""
    nodes = list(tree.nodes)
    index = {n.name: i for i, n in enumerate(nodes)}
    feeding = [[] for _ in nodes]  # per node: the nodes linked into its inputs (tree.links read once:
    consumers = [0] * len(nodes)  # a socket's .links property scans every link of the tree on each call)
    for link in tree.links:
        src, dst = index[link.from_node.name], index[link.to_node.name]
        feeding[dst].append(src)
        consumers[src] += 1
    depth = [0] * len(nodes)
    ready = [i for i, c in enumerate(consumers) if c == 0]
    while ready:
        i = ready.pop()
        for j in feeding[i]:
            depth[j] = max(depth[j], depth[i] + 1)
            consumers[j] -= 1
            if consumers[j] == 0:
                ready.append(j)
    rows = {}
    for n, d in zip(nodes, depth):
        k = rows.get(d, 0)
        rows[d] = k + 1
        n.location = (-dx * d, -dy * k)
