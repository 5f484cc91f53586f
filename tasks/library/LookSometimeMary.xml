<Action name="Ask MARY to look sometime" objectID="1" lambda="0.2" time="0, 0" description="An unmonitored remote Action (§5.6.1) to another robot: Look and dwell is sent to MARY's PTU pool, and the Task goes on (here: ends) without waiting for it" version="1">
  <Remote pool="mary/ptu" filename="LookAndDwell.xml" mode="unmonitored"/>
</Action>
