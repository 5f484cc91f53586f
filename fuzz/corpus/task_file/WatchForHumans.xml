<Action name="Watch for humans" objectID="1" placeholder="1" description="Holds the photograph-human Task open while its EL watches for people (§7.1.2, Fig. 7.4)">
  <ELstart>
    <ADD EL_ID="1" filename="HumanEntered.xml" comment="stays while the Task does"/>
  </ELstart>
</Action>
