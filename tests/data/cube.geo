// A unit cube in mm of 2 x 2 x 2 hexahedra, with its bottom face and its volume as physical
// groups: `gmsh cube.geo -3 -format msh41 -o cube.msh`, and the binary cube-bin.msh with `-bin`
Point(1) = {0, 0, 0}; Point(2) = {1, 0, 0}; Point(3) = {1, 1, 0}; Point(4) = {0, 1, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
Transfinite Curve {1, 2, 3, 4} = 3;
Transfinite Surface {1};
Recombine Surface {1};
out[] = Extrude {0, 0, 1} { Surface{1}; Layers{2}; Recombine; };
Physical Volume("cube", 5) = {out[1]};
Physical Surface("bottom", 6) = {1};
