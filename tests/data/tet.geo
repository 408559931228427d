// A unit cube in mm meshed with tetrahedra (kcview refuses them):
// `gmsh tet.geo -3 -format msh41 -o tet.msh`
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 1, 1, 1};
Mesh.MeshSizeMax = 1.0;
Physical Volume("tets", 1) = {1};
