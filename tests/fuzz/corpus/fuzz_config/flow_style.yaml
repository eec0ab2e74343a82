%YAML 1.2
---
tree: {resolution_m: 0.1, discretize: !!bool true}
sensor: &s {pixel_step: 4, max_range_m: 3.5}
limits: {max_points: 10, max_grid_cells: 100}
http: {port: 8080, bind_address: "127.0.0.1"}
name: |
  viewer
distortion: [0.1, -0.2, 0, 0, 0.05]
openni2: *s
...
