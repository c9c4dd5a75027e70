base: &b {width: 30, hidden: [512, 256]}
model:
  encoder: *b
  decoder:
    <<: *b
    dropout: 0.1
list:
  - {a: 1}
  - [x, "y", 1e-3, .inf, ~, true]
text: |
  two
  lines
