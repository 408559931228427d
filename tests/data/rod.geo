// A quarter Taylor rod (radius 3.2 mm, length 32.4 mm, in mm) as an O-grid of hexahedra: an
// inner square (corner on the diagonal at 1.9 mm) and two outer blocks up to the arc, 10
// elements across the radius, extruded along z in 100 layers. Made with Debian's gmsh 4.8.4:
// `gmsh rod.geo -3 -format msh41 -o rod.msh`
R = 3.2; L = 32.4; b = 1.6; c = 1.9;
n = 6; m = 6; layers = 100;
Point(1) = {0, 0, 0}; Point(2) = {b, 0, 0}; Point(3) = {c*Cos(Pi/4), c*Sin(Pi/4), 0};
Point(4) = {0, b, 0}; Point(5) = {R, 0, 0}; Point(6) = {R*Cos(Pi/4), R*Sin(Pi/4), 0};
Point(7) = {0, R, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Line(5) = {2, 5}; Circle(6) = {5, 1, 6}; Line(7) = {6, 3};
Circle(8) = {6, 1, 7}; Line(9) = {7, 4};
Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
Curve Loop(2) = {5, 6, 7, -2}; Plane Surface(2) = {2};
Curve Loop(3) = {-7, 8, 9, -3}; Plane Surface(3) = {3};
Transfinite Curve {1, 2, 3, 4, 6, 8} = n;
Transfinite Curve {5, 7, 9} = m;
Transfinite Surface {1, 2, 3};
Recombine Surface {1, 2, 3};
out[] = Extrude {0, 0, L} { Surface{1, 2, 3}; Layers{layers}; Recombine; };
Physical Volume("rod", 1) = {out[1], out[7], out[13]};
Physical Surface("impact", 2) = {1, 2, 3};
Mesh.MshFileVersion = 4.1;
