<Action name="Look together with MARY" objectID="1" lambda="0.2" time="3, 1" description="A mutual remote Action (§5.6.1) to another robot: MARY's PTU pool runs Look and dwell while this Action holds this robot's base" version="1">
  <Remote pool="mary/ptu" filename="LookAndDwell.xml" mode="mutual"/>
</Action>
