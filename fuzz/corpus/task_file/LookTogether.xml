<Action name="Look together" objectID="1" lambda="0.2" time="3, 1" description="A mutual remote Action (§5.6.1): the PTU pool's Look and dwell runs while this Action holds the base, as an aPlan that needs both Resources at once would" version="1">
  <Remote pool="ptu" filename="LookAndDwell.xml" mode="mutual"/>
</Action>
