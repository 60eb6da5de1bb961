"""The graph's names: its namespace and the topics every stage publishes and takes (REP 144 style).

Each name is defined here once. Node code uses the relative names (a node runs in the graph's
namespace, ``/maglev`` by the runner's ``--ros-args -r __ns:=``); the runner and the recorders, which
see the graph from outside, use :func:`qualified`.
"""

#: The namespace the runner starts every node of a graph in.
NAMESPACE = '/maglev'
