# Object types of the synthetic ocean drifter set (datasets.ocean.catalogue; format: leeway/data/catalogue.py).
#   air_area_m2 (A_a) and water_area_fraction (A_w / A_a): the areas the wind and the water act on
#     (a drogue adds water area); cd/cl given directly, or silhouette_m (plan view, metres) for the
#     coefficient CNN of the coefficients stage.
#   opendrift_category: the OpenDrift Leeway OBJKEY the OpenDrift baseline uses for the type.
#   The simulator moves the objects with its own hidden coefficients, not these.
objects:
  - id: life_raft_nb
    name: Life raft, no ballast, no drogue
    kind: inflatable
    description: >-
      Four-person inflatable life raft with no ballast, no canopy and no drogue; a round orange
      tube that rides high on the water and skates downwind.
    mass_kg: 30.0
    air_area_m2: 1.2
    water_area_fraction: 0.4
    opendrift_category: LIFE-RAFT-NB-2
    silhouette_m: [[0.831, 0.344], [0.344, 0.831], [-0.344, 0.831], [-0.831, 0.344], [-0.831, -0.344], [-0.344, -0.831], [0.344, -0.831], [0.831, -0.344]]
  - id: life_raft_db_drogue
    name: Life raft, deep ballast, canopy, drogue
    kind: inflatable
    description: >-
      Six-person life raft with deep ballast bags under the floor, a canopy and a sea anchor
      (drogue) streamed; it sits low in the water and resists the wind.
    mass_kg: 90.0
    air_area_m2: 2.2
    water_area_fraction: 2.5
    opendrift_category: LIFE-RAFT-DB-15
    silhouette_m: [[1.016, 0.421], [0.421, 1.016], [-0.421, 1.016], [-1.016, 0.421], [-1.016, -0.421], [-0.421, -1.016], [0.421, -1.016], [1.016, -0.421]]
  - id: person_in_water
    name: Person in the water, life jacket
    kind: person
    description: >-
      Person in the water wearing a life jacket, floating upright with only the head and shoulders
      above the surface.
    mass_kg: 80.0
    air_area_m2: 0.12
    water_area_fraction: 6.0
    opendrift_category: PIW-1
    cd: 1.0
    cl: 0.0
  - id: skiff
    name: Skiff, V-hull, empty
    kind: rigid
    description: >-
      Small open aluminium skiff with a V-hull, empty and undamaged, lying broadside with its
      freeboard to the wind.
    mass_kg: 250.0
    air_area_m2: 2.5
    water_area_fraction: 0.35
    opendrift_category: SKIFF-2
    silhouette_m: [[-2.0, -0.7], [1.0, -0.7], [1.6, -0.45], [2.0, 0.0], [1.6, 0.45], [1.0, 0.7], [-2.0, 0.7]]
  - id: life_raft_sb_canopy
    name: Life raft, shallow ballast, canopy, no drogue
    kind: inflatable
    description: >-
      Four-person life raft with shallow ballast pockets and a closed canopy, no sea anchor; the
      canopy catches the wind and the pockets hold it only part way.
    mass_kg: 45.0
    air_area_m2: 1.8
    water_area_fraction: 1.2
    opendrift_category: LIFE-RAFT-SB-7
    cd: 1.05
    cl: 0.10
  - id: person_survival_suit
    name: Person in the water, survival suit
    kind: person
    description: >-
      Person in the water in an insulated survival suit, floating face up on the back with the
      chest, arms and legs near the surface.
    mass_kg: 85.0
    air_area_m2: 0.25
    water_area_fraction: 3.5
    opendrift_category: PIW-4
    cd: 1.1
    cl: 0.15
  - id: sea_kayak
    name: Sea kayak with a person on the aft deck
    kind: rigid
    description: >-
      Plastic sea kayak, its paddler out of the cockpit lying on the aft deck; long and narrow, it
      turns across the wind and slides sideways.
    mass_kg: 110.0
    air_area_m2: 0.7
    water_area_fraction: 0.8
    opendrift_category: PERSON-POWERED-VESSEL-1
    cd: 0.9
    cl: 0.25
  - id: sport_boat
    name: Sport boat, no canvas, modified V-hull
    kind: rigid
    description: >-
      Six-metre open fibreglass sport boat with a modified V-hull and no canvas, adrift with the
      engine off, riding high with a large freeboard.
    mass_kg: 900.0
    air_area_m2: 4.5
    water_area_fraction: 0.3
    opendrift_category: SPORT-BOAT
    cd: 1.2
    cl: 0.2
