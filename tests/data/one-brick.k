*KEYWORD
*TITLE
one brick, 2 x 3 x 4 mm
$# LS-DYNA keyword deck, fixed format, by hand
*PART
$#                                                                         title
brick
$#     pid     secid       mid     eosid      hgid      grav    adpopt      tmid
         1         1         1         0         0         0         0         0
*SECTION_SOLID
         1         1
*MAT_ELASTIC
         1    7.85-9  200000.0       0.3
*NODE
$#   nid               x               y               z      tc      rc
       1        0.000000        0.000000        0.000000       0       0
       2        2.000000        0.000000        0.000000       0       0
       3        2.000000        3.000000        0.000000       0       0
       4        0.000000        3.000000        0.000000       0       0
       5        0.000000        0.000000        4.000000       0       0
       6        2.000000        0.000000        4.000000       0       0
       7        2.000000        3.000000        4.000000       0       0
       8        0.000000        3.000000        4.000000       0       0
*ELEMENT_SOLID
$#   eid     pid
       1       1
$#    n1      n2      n3      n4      n5      n6      n7      n8
       1       2       3       4       5       6       7       8
*SET_NODE_LIST_TITLE
base
$#     sid       da1       da2       da3       da4    solver
         7       0.0       0.0       0.0       0.0      MECH
$#    nid1      nid2      nid3      nid4      nid5      nid6      nid7      nid8
         1         2         3         4
*SET_SEGMENT_TITLE
top
$#     sid       da1       da2       da3       da4    solver
         3       0.0       0.0       0.0       0.0      MECH
$#      n1        n2        n3        n4        a1        a2        a3        a4
         5         6         7         8       0.0       0.0       0.0       0.0
*END
