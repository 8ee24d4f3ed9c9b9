# The paper's five leeway objects (Fig. "leewayobj").
#   air_area_m2 (A_a): surface exposed to wind, from the paper's CAD models.
#   mass_kg (m_o): measured masses.
#   water_area_fraction: A_w / A_a, assumed 10 % for inflatables and 25 % for the 3-D printed boats.
#   description: the text the sentence transformer embeds (paper §III-A style).
#   silhouette_m: plan-view outline, metres, x along the hull (bow at +x), counter-clockwise;
#                 the CNN of the coefficients stage rasterises it like the CFD geometries.
objects:
  - id: deformed_inflatable
    name: Deformed inflatable
    kind: inflatable
    air_area_m2: 4.067
    mass_kg: 1.0
    water_area_fraction: 0.10
    description: >-
      Deformed inflatable raft with an irregular, partly collapsed rounded outline. Constructed of
      thin flexible PVC that sags and wrinkles, with no canopy.
    silhouette_m: [[1.284, 0.000], [1.273, 0.215], [1.113, 0.396], [0.909, 0.536], [0.710, 0.658], [0.488, 0.748], [0.235, 0.762], [0.000, 0.702], [-0.198, 0.640], [-0.412, 0.632], [-0.686, 0.635], [-0.952, 0.561], [-1.089, 0.387], [-1.069, 0.180], [-0.995, 0.000], [-0.965, -0.163], [-0.959, -0.341], [-0.889, -0.524], [-0.724, -0.671], [-0.507, -0.778], [-0.269, -0.872], [-0.000, -0.944], [0.287, -0.928], [0.516, -0.792], [0.641, -0.594], [0.730, -0.430], [0.890, -0.317], [1.119, -0.189]]
  - id: orange_inflatable
    name: Orange inflatable
    kind: inflatable
    air_area_m2: 2.759
    mass_kg: 1.900
    water_area_fraction: 0.10
    description: >-
      Inflatable orange raft with rounded front and flat rear. Constructed of lightweight PVC with
      no canopy.
    silhouette_m: [[-0.800, -0.500], [0.300, -0.500], [0.429, -0.483], [0.550, -0.433], [0.654, -0.354], [0.733, -0.250], [0.783, -0.129], [0.800, 0.000], [0.783, 0.129], [0.733, 0.250], [0.654, 0.354], [0.550, 0.433], [0.429, 0.483], [0.300, 0.500], [-0.800, 0.500]]
  - id: banana_boat
    name: Banana boat
    kind: inflatable
    air_area_m2: 5.314
    mass_kg: 5.634
    water_area_fraction: 0.10
    description: >-
      Long yellow inflatable banana boat, a curved tube with tapered ends and side handles. Made of
      heavy-duty PVC, open seating on top and no canopy.
    silhouette_m: [[-1.500, 0.000], [-1.286, -0.237], [-1.071, -0.264], [-0.857, -0.274], [-0.643, -0.278], [-0.429, -0.280], [-0.214, -0.280], [0.000, -0.280], [0.214, -0.280], [0.429, -0.280], [0.643, -0.278], [0.857, -0.274], [1.071, -0.264], [1.286, -0.237], [1.500, 0.000], [1.286, 0.300], [1.071, 0.382], [0.857, 0.436], [0.643, 0.474], [0.429, 0.500], [0.214, 0.515], [0.000, 0.520], [-0.214, 0.515], [-0.429, 0.500], [-0.643, 0.474], [-0.857, 0.436], [-1.071, 0.382], [-1.286, 0.300]]
  - id: orange_3d_printed
    name: Mainly orange 3-D printed boat
    kind: rigid
    air_area_m2: 0.834
    mass_kg: 4.022
    water_area_fraction: 0.25
    description: >-
      Small mainly orange 3-D printed boat with a pointed bow and square stern. Rigid plastic hull
      with low sides and an open deck.
    silhouette_m: [[-0.450, -0.180], [-0.360, -0.180], [-0.270, -0.180], [-0.180, -0.180], [-0.090, -0.180], [0.000, -0.180], [0.090, -0.173], [0.180, -0.158], [0.270, -0.135], [0.360, -0.099], [0.450, -0.000], [0.360, 0.099], [0.270, 0.135], [0.180, 0.158], [0.090, 0.173], [0.000, 0.180], [-0.090, 0.180], [-0.180, 0.180], [-0.270, 0.180], [-0.360, 0.180], [-0.450, 0.180]]
  - id: red_black_3d_printed
    name: Mainly red and black 3-D printed boat
    kind: rigid
    air_area_m2: 0.932
    mass_kg: 5.000
    water_area_fraction: 0.25
    description: >-
      Small mainly red and black 3-D printed boat with a blunt rounded bow and square stern. Rigid
      plastic hull, slightly wider and heavier, with an open deck.
    silhouette_m: [[-0.500, -0.210], [-0.400, -0.210], [-0.300, -0.210], [-0.200, -0.210], [-0.100, -0.210], [0.000, -0.210], [0.100, -0.208], [0.200, -0.200], [0.300, -0.180], [0.400, -0.139], [0.500, -0.000], [0.400, 0.139], [0.300, 0.180], [0.200, 0.200], [0.100, 0.208], [0.000, 0.210], [-0.100, 0.210], [-0.200, 0.210], [-0.300, 0.210], [-0.400, 0.210], [-0.500, 0.210]]
