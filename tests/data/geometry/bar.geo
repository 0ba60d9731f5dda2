// A bar 20 x 5 x 10 mm of 1 mm hexahedra (a square extruded twice, in layers), in
// millimetres, with physical groups: the volume "bar", the faces "clamp" (x = 0) and
// "end" (x = 20 mm). Written by Gmsh 4.8.4 in formats 4.1 and 2.2, ASCII and binary,
// by `cargo xtask geometry`; the tests read all four and compare.
Point(1) = {0, 0, 0};
l[] = Extrude {20, 0, 0} { Point{1}; Layers{20}; };
s[] = Extrude {0, 5, 0} { Line{l[1]}; Layers{5}; Recombine; };
v[] = Extrude {0, 0, 10} { Surface{s[1]}; Layers{10}; Recombine; };
// v[0]: top, v[1]: volume, v[2..5]: the sides from the square's edges (y = 0, x = 20, y = 5, x = 0).
Physical Volume("bar") = {v[1]};
Physical Surface("clamp") = {v[5]};
Physical Surface("end") = {v[3]};
