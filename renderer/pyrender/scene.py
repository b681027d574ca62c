"""pyrender's `Scene`: a graph of `Node`s under an implicit world root, with the background
colour, the ambient light and the main camera. Poses are composed from a node's ancestors;
the queries (`get_nodes`, `has_node`, the sets of meshes, lights and cameras) are pyrender's.
The graph is kept as parent links (pyrender uses networkx; the behaviour is the same)."""
from __future__ import annotations

import numpy as np

from .camera import Camera
from .light import DirectionalLight, Light, PointLight, SpotLight
from .mesh import Mesh
from .node import Node
from .utils import format_color_vector


def _box_corners(bounds) -> np.ndarray:
    lo, hi = bounds
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


class Scene:
    """nodes: Nodes to add (their children come with them; a node may have one parent);
    bg_color: RGBA (4,) written as is where nothing is drawn (default opaque white);
    ambient_light: RGB (3,) (default black); name."""

    def __init__(self, nodes=None, bg_color=None, ambient_light=None, name=None):
        self.bg_color = bg_color
        self.ambient_light = ambient_light
        self.name = name
        self.clear()
        nodes = list(nodes) if nodes is not None else []
        parent = {n: None for n in nodes}
        for node in nodes:
            for child in node.children:
                if parent.get(child) is not None:
                    raise ValueError("Nodes may not have more than one parent")
                parent[child] = node
        for node, p in parent.items():
            if p is None:
                self.add_node(node)

    def clear(self) -> None:
        """Remove every node."""
        self._nodes = set()
        self._parent = {}          # node -> parent node, None for a child of the world
        self._name_to_nodes = {}
        self._obj_to_nodes = {}
        self._obj_name_to_nodes = {}
        self._main_camera_node = None
        self._camera_order = []    # camera nodes in the order they were added

    @property
    def name(self):
        return self._name

    @name.setter
    def name(self, value):
        self._name = None if value is None else str(value)

    @property
    def bg_color(self) -> np.ndarray:
        return self._bg_color

    @bg_color.setter
    def bg_color(self, value):
        self._bg_color = np.ones(4, np.float32) if value is None else format_color_vector(value, 4)

    @property
    def ambient_light(self) -> np.ndarray:
        return self._ambient_light

    @ambient_light.setter
    def ambient_light(self, value):
        self._ambient_light = np.zeros(3, np.float32) if value is None else format_color_vector(value, 3)

    @property
    def nodes(self) -> set:
        return self._nodes

    def _of(self, attr, kind=object) -> set:
        return {n for n in self._nodes if isinstance(getattr(n, attr), kind)}

    mesh_nodes = property(lambda self: self._of("mesh", Mesh))
    camera_nodes = property(lambda self: self._of("camera", Camera))
    point_light_nodes = property(lambda self: self._of("light", PointLight))
    spot_light_nodes = property(lambda self: self._of("light", SpotLight))
    directional_light_nodes = property(lambda self: self._of("light", DirectionalLight))
    light_nodes = property(lambda self: self._of("light", Light))
    meshes = property(lambda self: {n.mesh for n in self.mesh_nodes})
    cameras = property(lambda self: {n.camera for n in self.camera_nodes})
    point_lights = property(lambda self: {n.light for n in self.point_light_nodes})
    spot_lights = property(lambda self: {n.light for n in self.spot_light_nodes})
    directional_lights = property(lambda self: {n.light for n in self.directional_light_nodes})
    lights = property(lambda self: {n.light for n in self.light_nodes})

    @property
    def main_camera_node(self):
        """The node whose camera renders: the first camera node added, unless set."""
        return self._main_camera_node

    @main_camera_node.setter
    def main_camera_node(self, value):
        if value not in self._nodes:
            raise ValueError("New main camera node must already be in scene")
        self._main_camera_node = value

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) world-space box around the corners of every mesh node's mesh bounds; zeros
        for a scene without meshes. Computed when asked, so it never goes stale."""
        corners = [(_box_corners(n.mesh.bounds) @ self.get_pose(n)[:3, :3].T) + self.get_pose(n)[:3, 3]
                   for n in self.mesh_nodes]
        corners = [c for c in corners if np.all(np.isfinite(c))]
        if not corners:
            return np.zeros((2, 3))
        corners = np.vstack(corners)
        return np.array([corners.min(axis=0), corners.max(axis=0)])

    centroid = property(lambda self: np.mean(self.bounds, axis=0))
    extents = property(lambda self: np.diff(self.bounds, axis=0).reshape(-1))
    scale = property(lambda self: float(np.linalg.norm(self.extents)))

    def add(self, obj, name=None, pose=None, parent_node=None, parent_name=None) -> Node:
        """Add a Mesh, Light or Camera in a new Node (named `name`, local transform `pose`)
        under `parent_node`, or the single node named `parent_name`, or the world."""
        if isinstance(obj, Mesh):
            node = Node(name=name, matrix=pose, mesh=obj)
        elif isinstance(obj, Light):
            node = Node(name=name, matrix=pose, light=obj)
        elif isinstance(obj, Camera):
            node = Node(name=name, matrix=pose, camera=obj)
        else:
            raise TypeError("Unrecognized object type")
        if parent_node is None and parent_name is not None:
            found = self.get_nodes(name=parent_name)
            if len(found) != 1:
                raise ValueError(f"{'No' if not found else 'More than one'} parent node with "
                                 f"name {parent_name} found")
            parent_node = next(iter(found))
        self.add_node(node, parent_node=parent_node)
        return node

    def get_nodes(self, node=None, name=None, obj=None, obj_name=None) -> set:
        """The nodes matching every criterion given: `node` itself, a node `name`, holding
        `obj`, holding an object named `obj_name`."""
        if node is not None:
            return {node} if node in self._nodes else set()
        found = set(self._nodes)
        for table, key in ((self._name_to_nodes, name), (self._obj_to_nodes, obj),
                           (self._obj_name_to_nodes, obj_name)):
            if key is not None:
                found &= table.get(key, set())
        return found

    def add_node(self, node, parent_node=None) -> None:
        """Add `node` and its children under `parent_node` (a node already in the scene) or
        the world."""
        if node in self._nodes:
            raise ValueError("Node already in scene")
        if parent_node is not None and parent_node not in self._nodes:
            raise ValueError("Parent node must already be in scene")
        self._nodes.add(node)
        self._parent[node] = parent_node
        if parent_node is not None and node not in parent_node.children:
            parent_node.children.append(node)
        if node.name is not None:
            self._name_to_nodes.setdefault(node.name, set()).add(node)
        for obj in (node.mesh, node.camera, node.light):
            if obj is not None:
                self._obj_to_nodes.setdefault(obj, set()).add(node)
                if obj.name is not None:
                    self._obj_name_to_nodes.setdefault(obj.name, set()).add(node)
        if node.camera is not None:
            self._camera_order.append(node)
            if self._main_camera_node is None:
                self._main_camera_node = node
        for child in node.children:
            self.add_node(child, node)

    def has_node(self, node) -> bool:
        return node in self._nodes

    def remove_node(self, node) -> None:
        """Remove `node` and its subtree; it leaves its parent's children (its own children
        list is kept, so it can be added back whole)."""
        parent = self._parent.get(node)
        self._remove(node)
        if parent is not None:
            parent.children.remove(node)

    def _remove(self, node) -> None:
        if node not in self._nodes:
            raise ValueError("Node must already be in scene")
        self._nodes.remove(node)
        del self._parent[node]
        for child in node.children:
            self._remove(child)
        for table, key in ((self._name_to_nodes, node.name),):
            if key is not None and key in table:
                table[key].discard(node)
                if not table[key]:
                    del table[key]
        for obj in (node.mesh, node.camera, node.light):
            if obj is None:
                continue
            for table, key in ((self._obj_to_nodes, obj), (self._obj_name_to_nodes, obj.name)):
                if key is not None and key in table:
                    table[key].discard(node)
                    if not table[key]:
                        del table[key]
        if node in self._camera_order:
            self._camera_order.remove(node)
            if self._main_camera_node is node:
                self._main_camera_node = self._camera_order[0] if self._camera_order else None

    def get_pose(self, node) -> np.ndarray:
        """(4, 4) float64 world pose of `node`: its ancestors' matrices times its own."""
        if node not in self._nodes:
            raise ValueError("Node must already be in scene")
        pose = np.eye(4)
        while node is not None:
            pose = node.matrix @ pose
            node = self._parent[node]
        return pose

    def set_pose(self, node, pose) -> None:
        """Set `node`'s local transform to the (4, 4) `pose`, kept exactly."""
        if node not in self._nodes:
            raise ValueError("Node must already be in scene")
        node._set_exact_matrix(pose)

    @staticmethod
    def from_trimesh_scene(trimesh_scene, bg_color=None, ambient_light=None) -> "Scene":
        """A Scene with one mesh node per geometry instance of a trimesh.Scene, placed by its
        graph's world transforms (each geometry's Mesh shared between its instances)."""
        meshes = {name: Mesh.from_trimesh(g) for name, g in trimesh_scene.geometry.items()}
        scene = Scene(bg_color=bg_color, ambient_light=ambient_light)
        for node_name in trimesh_scene.graph.nodes_geometry:
            pose, geometry = trimesh_scene.graph[node_name]
            scene.add(meshes[geometry], pose=pose)
        return scene
