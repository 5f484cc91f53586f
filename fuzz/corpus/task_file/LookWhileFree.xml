<Action name="Look while free" objectID="1" lambda="0.2" time="3, 1" description="A monitored remote Action (§5.6.1): a placeholder waits here until the PTU pool's Look and dwell ran; the base is free for other Actions meanwhile, the Task is not" version="1">
  <Remote pool="ptu" filename="LookAndDwell.xml" mode="monitored"/>
</Action>
