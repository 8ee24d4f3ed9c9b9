# plan-view silhouette of a new object for `leeway forecast --silhouette` (metres, bow at +x)
silhouette_m: [[-1.1, -0.55], [0.5, -0.55], [0.95, -0.3], [1.2, 0.0], [0.95, 0.3], [0.5, 0.55], [-1.1, 0.55]]
