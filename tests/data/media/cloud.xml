<scene version="3.0.0">
    <!-- A heterogeneous cloud: the density of cloud.vol (16^3 voxels, one channel, made
         by tests/support/vol.rs) placed by its own bounding box (use_grid_bbox) inside a
         null cube that bounds it, in the room of room.xml. Written for Weld's tests after
         Mitsuba 3's documentation (heterogeneous medium, gridvolume). -->
    <include filename="room.xml"/>

    <medium type="heterogeneous" id="cloud">
        <volume type="gridvolume" name="sigma_t">
            <string name="filename" value="cloud.vol"/>
            <boolean name="use_grid_bbox" value="true"/>
            <string name="filter_type" value="trilinear"/>
            <string name="wrap_mode" value="clamp"/>
        </volume>
        <volume type="constvolume" name="albedo">
            <rgb name="value" value="0.9, 0.9, 0.9"/>
        </volume>
        <float name="scale" value="6"/>
        <phase type="hg"><float name="g" value="0.5"/></phase>
    </medium>

    <!-- cloud.vol's box is [-0.5, 0.5] x [-0.7, 0.3] x [-0.5, 0.5] -->
    <shape type="cube">
        <transform name="to_world"><scale value="0.5"/><translate y="-0.2"/></transform>
        <bsdf type="null"/>
        <ref name="interior" id="cloud"/>
    </shape>
</scene>
