# The demo's training on configs/data/small_seed1.yaml (another seed, other people):
#   mvpose synth --config configs/data/small_seed1.yaml --out data/small_seed1
_base_: demo.yaml
data:
  root: data/small_seed1
  subjects: [U01, U02, U03, U04, U05, U06, U07, U08, U09, U10, U11, U12, U13, U14, U15, U16, U17,
             U18, U19, U20, U21, U22, U23, U24, U25, U26, U27, U28, U29, U30, U31, U32, U33, U34,
             U35, U36, U37, U38, U39, U40, U41, U42, U43, U44, U45, U46, U47, U48, U49, U50, U51,
             U52, U53, U54, U55, U56, U57, U58, U59, U60, U61, U62, U63, U64, U65, U66, U67, U68,
             U69, U70, U71, U72, U73, U74, U75, U76, U77, U78, U79, U80]
val:
  subjects: [V1, V2, V3, V4, V5, V6, V7, V8, V9, V10, V11, V12]
