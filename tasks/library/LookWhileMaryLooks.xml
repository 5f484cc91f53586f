<Action name="Look while MARY looks" objectID="1" lambda="0.2" time="3, 1" description="A monitored remote Action (§5.6.1) to another robot: a placeholder holds the Task until MARY's PTU pool ran Look and dwell; this robot's base is free meanwhile" version="1">
  <Remote pool="mary/ptu" filename="LookAndDwell.xml" mode="monitored"/>
</Action>
