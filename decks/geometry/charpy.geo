// Charpy V-notch specimen, 55 x 10 x 10 mm, 2 mm deep 45-degree notch in the face y = 0
// (as decks/charpy.peri builds it from primitives), in millimetres. The profile in the
// x-y plane is meshed with quadrilaterals of about 1 mm and extruded along z in 10
// layers, so the volume is hexahedra (and wedges where the profile has triangles).
// Regenerate with `cargo xtask geometry` (needs gmsh on PATH; made with Gmsh 4.8.4).
// h = 1.13 mm gives 547 quadrilaterals of about 1 mm in the profile: 5 470 hexahedra,
// against the 5 480 nodes of the 1 mm lattice that decks/charpy.peri fills.
// `gmsh -setnumber h 2.3 -setnumber layers 5` makes charpy-2mm.msh, for the coarse runs.
DefineConstant[ h = 1.13, layers = 10 ];
w = 2.0 * Tan(Pi / 8);
Point(1) = {0, 0, 0, h};
Point(2) = {27.5 - w, 0, 0, h};
Point(3) = {27.5, 2, 0, h};
Point(4) = {27.5 + w, 0, 0, h};
Point(5) = {55, 0, 0, h};
Point(6) = {55, 10, 0, h};
Point(7) = {0, 10, 0, h};
For i In {1:6}
  Line(i) = {i, i + 1};
EndFor
Line(7) = {7, 1};
Curve Loop(1) = {1:7};
Plane Surface(1) = {1};
Recombine Surface{1};
out[] = Extrude {0, 0, 10} { Surface{1}; Layers{layers}; Recombine; };
// out[0]: the top face, out[1]: the volume, out[2..8]: the sides from lines 1..7.
Physical Volume("specimen") = {out[1]};
Physical Surface("notch") = {out[3], out[4]};
Physical Surface("struck") = {out[7]};
Physical Surface("ends") = {out[8], out[6]};
