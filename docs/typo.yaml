# yaml-language-server: $schema=../schema/easc-model.schema.json
# A model with mistakes, for the README's "An error as you see it": `easc check docs/typo.yaml`.
easc: 1
name: typo
duration: 0 s
rates: { loop: 1 ms, sequence: 1 ms }
components: { cart: { kind: plant, params: { mass: -1 kg, damping: 1 N/m } } }
connections: []
