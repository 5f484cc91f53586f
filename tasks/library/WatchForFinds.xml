<Action name="Watch for finds" objectID="1" placeholder="1" description="Holds the point-at-finds Task open while its EL watches for what the object search finds">
  <ELstart>
    <ADD EL_ID="1" filename="ObjectFound.xml" comment="stays while the Task does"/>
  </ELstart>
</Action>
