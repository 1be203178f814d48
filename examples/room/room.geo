// A small 2-D room for the tutorial (docs/tutorial.md): 1.5 m x 1.2 m with one slanted, absorbing
// corner wall, a primary-source region in one corner and a loudspeaker region in the opposite one.
// Units: m. gmsh physical groups become wall tags (curves) and regions (surfaces) of the mesh.
//
//   gmsh -2 room.geo -o room.msh                          (nominal mesh, h = 0.05 m)
//   gmsh -2 room.geo -setnumber h 0.025 -o room_fine.msh  (truth mesh, h / 2)

h = DefineNumber[0.05, Name "Parameters/element size h (m)"];
Mesh.MshFileVersion = 2.2;

Lx = 1.5;  Ly = 1.2;     // bounding box, m
cx = 0.4;  cy = 0.3;     // the cut corner (north-east): the slanted wall runs from (Lx, Ly - cy) to (Lx - cx, Ly)
a = 0.12;                // side of the square source and loudspeaker regions, m

Point(1) = {0, 0, 0, h};
Point(2) = {a, 0, 0, h};
Point(3) = {Lx, 0, 0, h};
Point(4) = {Lx, Ly - cy, 0, h};
Point(5) = {Lx - cx, Ly, 0, h};
Point(6) = {a, Ly, 0, h};
Point(7) = {0, Ly, 0, h};
Point(8) = {0, Ly - a, 0, h};
Point(9) = {0, a, 0, h};
Point(10) = {a, a, 0, h};
Point(11) = {a, Ly - a, 0, h};

Line(1) = {1, 2};    // south wall, under the source
Line(2) = {2, 3};    // south wall
Line(3) = {3, 4};    // east wall
Line(4) = {4, 5};    // the slanted wall (absorbing)
Line(5) = {5, 6};    // north wall
Line(6) = {6, 7};    // north wall, over the loudspeaker
Line(7) = {7, 8};    // west wall, behind the loudspeaker
Line(8) = {8, 9};    // west wall
Line(9) = {9, 1};    // west wall, behind the source
Line(10) = {2, 10};  // inner edges of the two squares
Line(11) = {10, 9};
Line(12) = {8, 11};
Line(13) = {11, 6};

Curve Loop(1) = {1, 10, 11, 9};
Plane Surface(1) = {1};                                     // primary-source region
Curve Loop(2) = {12, 13, 6, 7};
Plane Surface(2) = {2};                                     // loudspeaker region
Curve Loop(3) = {2, 3, 4, 5, -13, -12, 8, -11, -10};
Plane Surface(3) = {3};                                     // the rest of the air

Physical Curve("absorber") = {4};
Physical Curve("walls") = {1, 2, 3, 5, 6, 7, 8, 9};
Physical Surface("source") = {1};
Physical Surface("speaker") = {2};
Physical Surface("air") = {3};
