# A new random camera rig for every sequence (subject, action, trial): 4 cameras per rig file, of
# which 2 to 4 are in use (the others' views are marked missing), at random azimuths, heights,
# distances and focal lengths; written to labels/cameras/<subject>/<action>-<trial>.yaml.
# Otherwise the small preset: 2 training subjects, 1 unseen test subject, 3 actions of 0.8 s.
_base_: small.yaml
rig:
  preset: random
  per_sequence: true
  min_cameras: 2
  max_cameras: 4
